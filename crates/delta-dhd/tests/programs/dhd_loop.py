"""The haptic application through the SDK's Python bindings
(forcedimension_core, which loads $FDSDK/lib/release/lin-x86_64-gcc/libdrd.so.*):
a gravity-compensation loop and a spring loop (F = -k x, k = 200 N/m), each
for 1 s of device time. Usage: python dhd_loop.py WORKSPACE_RADIUS_M.
Exit 0 when every check passes."""
import ctypes
import math
import sys
import time

from forcedimension_core import dhd, drd
from forcedimension_core.dhd import os_independent as osi

radius = float(sys.argv[1]) if len(sys.argv) > 1 else 0.02
print("SDK", dhd.getSDKVersion())
if dhd.open() < 0:
    print("FAIL: dhd.open:", dhd.errorGetLastStr())
    sys.exit(1)
print("device", dhd.getSystemName(), "type", dhd.getSystemType(), "initialized", drd.isInitialized())
out = [0.0, 0.0, 0.0]
dhd.getPosition(out)
print("position", out)
ok = True
if dhd.enableForce(True) < 0:
    print("FAIL: dhd.enableForce:", dhd.errorGetLastStr())
    sys.exit(1)

n, worst = 0, 0.0
t0, w0 = osi.getTime(), time.monotonic()
while osi.getTime() - t0 < 1.0:
    dhd.getPosition(out)
    dhd.setForce([0.0, 0.0, 0.0])
    worst = max(worst, math.sqrt(sum(v * v for v in out)))
    n += 1
dev_s, wall = osi.getTime() - t0, time.monotonic() - w0
print(f"gravity: {n} iterations in {dev_s:.3f} s of device time ({n / dev_s:.0f} Hz device, "
      f"{n / wall:.0f} Hz wall), max offset {worst * 1e3:.2f} mm")
if worst > radius:
    print("FAIL: left the workspace")
    ok = False

t0 = osi.getTime()
while osi.getTime() - t0 < 0.15:
    dhd.setForce([0.0, -0.5, 0.0])
dhd.getPosition(out)
pushed = math.sqrt(sum(v * v for v in out))
nearest, farthest, m = pushed, 0.0, 0
t1, w0 = osi.getTime(), time.monotonic()
while osi.getTime() - t0 < 1.0:
    dhd.getPosition(out)
    dhd.setForce([-200.0 * v for v in out])
    r = math.sqrt(sum(v * v for v in out))
    nearest, farthest = min(nearest, r), max(farthest, r)
    m += 1
dev_s, wall = osi.getTime() - t1, time.monotonic() - w0
print(f"spring: pushed {pushed * 1e3:.2f} mm, nearest {nearest * 1e3:.2f} mm, farthest {farthest * 1e3:.2f} mm; "
      f"{m} iterations ({m / dev_s:.0f} Hz device, {m / wall:.0f} Hz wall)")
if pushed < 0.002:
    print("FAIL: the push did not move the handle")
    ok = False
if nearest > 0.3 * pushed:
    print("FAIL: the spring did not pull the handle back")
    ok = False
if farthest > radius:
    print("FAIL: left the workspace")
    ok = False
grip = ctypes.c_double()
if dhd.getGripperAngleRad(grip) != -1:
    print("FAIL: the gripper is not reported as not available")
    ok = False
dhd.enableForce(False)
dhd.close()
print("PASS" if ok else "FAILED")
sys.exit(0 if ok else 1)
