// The same haptic application in C++, written as against the SDK's own
// header: the trailing device ID (and DHD_ON defaults) are left out.
// Usage: dhd_loop_cpp WORKSPACE_RADIUS_M. Exit 0 when every check passes.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "dhdc.h"

static double wall_s() {
    using clock = std::chrono::steady_clock;
    return std::chrono::duration<double>(clock::now().time_since_epoch()).count();
}

int main(int argc, char **argv) {
    const double radius = argc > 1 ? std::atof(argv[1]) : 0.02;
    if (dhdOpen() < 0) {
        std::printf("FAIL: dhdOpen: %s\n", dhdErrorGetLastStr());
        return 1;
    }
    std::printf("device %s, type %d\n", dhdGetSystemName(), dhdGetSystemType());
    dhdSetGravityCompensation();  // DHD_ON by default
    if (dhdEnableForce(DHD_ON) < 0) {
        std::printf("FAIL: dhdEnableForce: %s\n", dhdErrorGetLastStr());
        return 1;
    }
    double x, y, z, vx, vy, vz;
    long n = 0;
    double worst = 0.0, t0 = dhdGetTime(), w0 = wall_s();
    while (dhdGetTime() - t0 < 1.0) {
        dhdGetPosition(&x, &y, &z);
        dhdGetLinearVelocity(&vx, &vy, &vz);
        dhdSetForceAndTorque(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        worst = std::fmax(worst, std::sqrt(x * x + y * y + z * z));
        n++;
    }
    double dev_s = dhdGetTime() - t0, w = wall_s() - w0;
    std::printf("gravity: %ld iterations in %.3f s of device time (%.0f Hz device, %.0f Hz wall), max offset %.2f mm\n",
                n, dev_s, n / dev_s, n / w, worst * 1e3);
    bool ok = worst <= radius;
    if (!ok) std::printf("FAIL: left the workspace\n");
    t0 = dhdGetTime();
    while (dhdGetTime() - t0 < 0.15) dhdSetForce(0.0, 0.5, 0.0);
    dhdGetPosition(&x, &y, &z);
    const double pushed = std::sqrt(x * x + y * y + z * z);
    double nearest = pushed, farthest = 0.0;
    long m = 0;
    const double t1 = dhdGetTime();
    w0 = wall_s();
    while (dhdGetTime() - t0 < 1.0) {
        dhdGetPosition(&x, &y, &z);
        dhdSetForce(-200.0 * x, -200.0 * y, -200.0 * z);
        const double r = std::sqrt(x * x + y * y + z * z);
        nearest = std::fmin(nearest, r);
        farthest = std::fmax(farthest, r);
        m++;
    }
    dev_s = dhdGetTime() - t1;
    w = wall_s() - w0;
    std::printf("spring: pushed %.2f mm, nearest %.2f mm, farthest %.2f mm; %ld iterations (%.0f Hz device, %.0f Hz wall)\n",
                pushed * 1e3, nearest * 1e3, farthest * 1e3, m, m / dev_s, m / w);
    if (pushed < 0.002) { std::printf("FAIL: the push did not move the handle\n"); ok = false; }
    if (nearest > 0.3 * pushed) { std::printf("FAIL: the spring did not pull the handle back\n"); ok = false; }
    if (farthest > radius) { std::printf("FAIL: left the workspace\n"); ok = false; }
    dhdEnableForce(DHD_OFF);
    dhdClose();
    std::printf(ok ? "PASS\n" : "FAILED\n");
    return ok ? 0 : 1;
}
