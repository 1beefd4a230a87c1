//! The SDK's standard functions (dhdc.h "standard SDK" and the
//! OS-independent utilities): opening, identification, status, position,
//! velocity, force, the SDK's 3-DOF answers for orientation and torque.

use std::cell::Cell;
use std::os::raw::{c_char, c_int, c_uint, c_ulong, c_void};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use delta_core::nalgebra::Matrix3;
use delta_proto::{FaultCode, StateId};

use crate::{
    api, call, check_id, close_device, code_of, device, open_device, ret, set_error, with_opened, write1,
    write3, write_matrix, DhdError, DHD_DEVICE_DELTA3, DHD_DEVICE_FALCON, DHD_MOTOR_SATURATED, ERROR_STRINGS,
    LAST_ERROR, LINK_ENV, SDK_VERSION,
};

const DHD_MAX_STATUS: usize = 17;

fn host_clock() -> Instant {
    static START: OnceLock<Instant> = OnceLock::new();
    *START.get_or_init(Instant::now)
}

/// Opens the first device (see the crate documentation); its ID (0).
#[no_mangle]
pub extern "C" fn dhdOpen() -> c_int {
    open_device()
}

/// Opens device `id` (only 0 exists).
#[no_mangle]
pub extern "C" fn dhdOpenID(id: c_char) -> c_int {
    if id != 0 {
        set_error(DhdError::InvalidIndex);
        return -1;
    }
    open_device()
}

/// Opens the first device of type `device_type`: the type it reports
/// (`DHD_DEVICE_FALCON`) or `DHD_DEVICE_DELTA3` (what it is).
#[no_mangle]
pub extern "C" fn dhdOpenType(device_type: c_int) -> c_int {
    if device_type != DHD_DEVICE_FALCON && device_type != DHD_DEVICE_DELTA3 {
        set_error(DhdError::NoDeviceFound);
        return -1;
    }
    open_device()
}

/// Opening by serial number: not available (the device has none).
#[no_mangle]
pub extern "C" fn dhdOpenSerial(_serial: c_int) -> c_int {
    crate::not_available();
    -1
}

/// Forces off; the session stays for the next open in this process (the
/// device stays homed, as an SDK device stays calibrated).
#[no_mangle]
pub extern "C" fn dhdClose(id: c_char) -> c_int {
    close_device(id)
}

/// Devices configured: 1 when [`LINK_ENV`] names a valid backend.
#[no_mangle]
pub extern "C" fn dhdGetDeviceCount() -> c_int {
    let spec = std::env::var(LINK_ENV).unwrap_or_else(|_| "sim".into());
    match delta_api::open::parse(&spec) {
        Ok(_) => 1,
        Err(_) => {
            set_error(DhdError::Configuration);
            -1
        }
    }
}

/// Devices available (configured and not open).
#[no_mangle]
pub extern "C" fn dhdGetAvailableCount() -> c_int {
    match dhdGetDeviceCount() {
        n if n < 0 => n,
        n => n - c_int::from(device(-1).is_ok()),
    }
}

/// Selects the default device (only 0).
#[no_mangle]
pub extern "C" fn dhdSetDevice(id: c_char) -> c_int {
    ret(check_id(id).map(|()| 0))
}

/// The default device's ID (0), −1 when none is open.
#[no_mangle]
pub extern "C" fn dhdGetDeviceID() -> c_int {
    ret(device(-1).map(|_| 0))
}

/// The device's model name from its specifications record.
#[no_mangle]
pub extern "C" fn dhdGetSystemName(id: c_char) -> *const c_char {
    static NAME: OnceLock<std::ffi::CString> = OnceLock::new();
    match device(id) {
        Ok(d) => NAME
            .get_or_init(|| {
                let name = d.specs().model_name().replace('\0', "");
                std::ffi::CString::new(name).unwrap_or_default()
            })
            .as_ptr(),
        Err(e) => {
            set_error(e);
            std::ptr::null()
        }
    }
}

/// `DHD_DEVICE_FALCON` (60). Applications (CHAI3D among them) take the
/// force, stiffness and workspace of a device from a fixed table per type;
/// of the SDK's 3-DOF types (delta.3: 20 N, 0.15 m workspace radius;
/// omega.3: 12 N, 0.075 m; Falcon: 8 N, 0.04 m in CHAI3D 3.3.0's table)
/// only the Falcon's overstates neither this device's force (5.0 N) nor its
/// workspace radius (25.6 mm) by more than 2× (1.6× and 1.6×). The true
/// figures are those of the specifications record (`dhdGetMaxForce`,
/// docs/applications-sdk.md).
#[no_mangle]
pub extern "C" fn dhdGetSystemType(id: c_char) -> c_int {
    call(id, |_| Ok(DHD_DEVICE_FALCON))
}

/// Hardware revision: 0.
#[no_mangle]
pub extern "C" fn dhdGetSystemRev(id: c_char) -> c_int {
    call(id, |_| Ok(0))
}

/// The firmware version as major.minor (e.g. 0.2).
#[no_mangle]
pub extern "C" fn dhdGetVersion(ver: *mut f64, id: c_char) -> c_int {
    call(id, |d| {
        let [major, minor, _] = d.info().firmware_version;
        write1(ver, f64::from(major) + f64::from(minor) / 10.0)
    })
}

/// The firmware version as text ("major.minor.patch"), cut to `size`
/// bytes with its terminating zero.
#[no_mangle]
pub extern "C" fn dhdGetVersionStr(buffer: *mut c_char, size: usize, id: c_char) -> c_int {
    call(id, |d| {
        let [a, b, c] = d.info().firmware_version;
        write_str(buffer, size, &format!("{a}.{b}.{c}"))
    })
}

/// Copies `s` and a zero into the caller's buffer of `size` bytes.
fn write_str(buffer: *mut c_char, size: usize, s: &str) -> Result<c_int, DhdError> {
    if buffer.is_null() {
        return Err(DhdError::NullArgument);
    }
    if size == 0 {
        return Err(DhdError::Invalid);
    }
    let n = s.len().min(size - 1);
    // SAFETY: non-null, `size` bytes writable (the caller's contract), n < size.
    unsafe {
        std::ptr::copy_nonoverlapping(s.as_ptr().cast::<c_char>(), buffer, n);
        *buffer.add(n) = 0;
    }
    Ok(0)
}

/// Serial number: 0 (the device has none).
#[no_mangle]
pub extern "C" fn dhdGetSerialNumber(sn: *mut u16, id: c_char) -> c_int {
    call(id, |_| write1(sn, 0))
}

/// [`SDK_VERSION`].
#[no_mangle]
pub extern "C" fn dhdGetSDKVersion(
    major: *mut c_int,
    minor: *mut c_int,
    release: *mut c_int,
    revision: *mut c_int,
) {
    for (p, v) in [major, minor, release, revision].into_iter().zip(SDK_VERSION) {
        let _ = write1(p, v);
    }
}

/// "3.17.5 (delta-haptics VERSION)".
#[no_mangle]
pub extern "C" fn dhdGetSDKVersionStr() -> *const c_char {
    static TEXT: OnceLock<std::ffi::CString> = OnceLock::new();
    TEXT.get_or_init(|| {
        let [a, b, c, _] = SDK_VERSION;
        std::ffi::CString::new(format!(
            "{a}.{b}.{c} (delta-haptics {})",
            env!("CARGO_PKG_VERSION")
        ))
        .unwrap_or_default()
    })
    .as_ptr()
}

/// The calling thread's last error code.
#[no_mangle]
pub extern "C" fn dhdErrorGetLast() -> c_int {
    LAST_ERROR.with(Cell::get)
}

/// The calling thread's last error, as text.
#[no_mangle]
pub extern "C" fn dhdErrorGetLastStr() -> *const c_char {
    dhdErrorGetStr(dhdErrorGetLast())
}

/// The text of error code `error`.
#[no_mangle]
pub extern "C" fn dhdErrorGetStr(error: c_int) -> *const c_char {
    usize::try_from(error)
        .ok()
        .and_then(|i| ERROR_STRINGS.get(i))
        .unwrap_or(&c"unknown error")
        .as_ptr()
}

/// Ticks waited at most for the device's state to show a mode change
/// (its acknowledgement came first; the state follows within a tick or two).
const MODE_SETTLE_TICKS: usize = 200;

/// Forces on (force-command mode: gravity compensation plus the
/// application's force) or off (motors off). Idempotent at once: a second
/// `dhdEnableForce(DHD_ON)` right after the first succeeds (the call
/// returns once the device's state shows the new mode).
#[no_mangle]
pub extern "C" fn dhdEnableForce(val: u8, id: c_char) -> c_int {
    let on = val != 0;
    let r = call(id, |d| {
        if on && d.is_active() {
            return Ok(0);
        }
        api(d.enable_force(on))?;
        for _ in 0..MODE_SETTLE_TICKS {
            if d.is_active() == on {
                break;
            }
            d.wait_tick().map_err(|e| code_of(&e))?;
        }
        Ok(0)
    });
    if r >= 0 {
        let _ = with_opened(id, |o| {
            o.force_on = on;
            Ok(())
        });
    }
    r
}

/// Position of the handle about the centre of the workspace, m.
#[no_mangle]
pub extern "C" fn dhdGetPosition(px: *mut f64, py: *mut f64, pz: *mut f64, id: c_char) -> c_int {
    call(id, |d| write3([px, py, pz], position(d)))
}

/// The handle's position about the centre, m.
pub(crate) fn position(d: &delta_api::Device) -> [f64; 3] {
    let x = d.position();
    let c = d.specs().workspace_centre_m;
    [0, 1, 2].map(|i| x[i] - f64::from(c[i]))
}

/// Velocity of the handle (the device's estimate), m/s.
#[no_mangle]
pub extern "C" fn dhdGetLinearVelocity(vx: *mut f64, vy: *mut f64, vz: *mut f64, id: c_char) -> c_int {
    call(id, |d| write3([vx, vy, vz], d.velocity()))
}

/// The force the device applies (after its motor limit), N.
#[no_mangle]
pub extern "C" fn dhdGetForce(fx: *mut f64, fy: *mut f64, fz: *mut f64, id: c_char) -> c_int {
    call(id, |d| write3([fx, fy, fz], d.force()))
}

/// The force and a zero torque (no wrist).
#[no_mangle]
pub extern "C" fn dhdGetForceAndTorque(
    fx: *mut f64,
    fy: *mut f64,
    fz: *mut f64,
    tx: *mut f64,
    ty: *mut f64,
    tz: *mut f64,
    id: c_char,
) -> c_int {
    call(id, |d| {
        write3([tx, ty, tz], [0.0; 3])?;
        write3([fx, fy, fz], d.force())
    })
}

/// The force, a zero torque and a zero gripper force.
#[no_mangle]
pub extern "C" fn dhdGetForceAndTorqueAndGripperForce(
    fx: *mut f64,
    fy: *mut f64,
    fz: *mut f64,
    tx: *mut f64,
    ty: *mut f64,
    tz: *mut f64,
    fg: *mut f64,
    id: c_char,
) -> c_int {
    call(id, |d| {
        write1(fg, 0.0)?;
        write3([tx, ty, tz], [0.0; 3])?;
        write3([fx, fy, fz], d.force())
    })
}

/// Sends `f` (N, the SDK's frame) limited to `dhdSetMaxForce`'s limit;
/// zero while forces are off. `DHD_MOTOR_SATURATED` when the device had
/// to limit the last one.
pub(crate) fn set_force(f: [f64; 3], id: c_char) -> c_int {
    // One uncontended lock (the application's threads', never the I/O
    // thread's) around a call that never waits or allocates.
    ret(with_opened(id, |o| {
        if o.regulation.is_some() {
            // The DRD regulation owns the force while it runs
            // (`drdSetForceAndTorqueAndGripperForce` gives the application's).
            return Ok(0);
        }
        send_force(&o.device, if o.force_on { f } else { [0.0; 3] }, o.max_force_n)
    }))
}

/// Sends `f` (N) limited to `max_n`; `DHD_MOTOR_SATURATED` when the
/// device limited the last one.
pub(crate) fn send_force(
    d: &delta_api::Device,
    mut f: [f64; 3],
    max_n: Option<f64>,
) -> Result<c_int, DhdError> {
    if let Some(m) = max_n {
        let n = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        if n > m {
            f = f.map(|v| v * m / n);
        }
    }
    match d.set_force(f) {
        Ok(true) => Ok(DHD_MOTOR_SATURATED),
        Ok(false) => Ok(0),
        Err(e) => Err(code_of(&e)),
    }
}

/// Sets the force, N; `DHD_MOTOR_SATURATED` when the device had to limit
/// the last one. Ignored (zero) while forces are off.
#[no_mangle]
pub extern "C" fn dhdSetForce(fx: f64, fy: f64, fz: f64, id: c_char) -> c_int {
    set_force([fx, fy, fz], id)
}

/// The force; the torques are ignored (no wrist: the SDK applies only the
/// force on its 3-DOF devices).
#[no_mangle]
pub extern "C" fn dhdSetForceAndTorque(
    fx: f64,
    fy: f64,
    fz: f64,
    _tx: f64,
    _ty: f64,
    _tz: f64,
    id: c_char,
) -> c_int {
    set_force([fx, fy, fz], id)
}

/// The force; the gripper force is ignored (no gripper). CHAI3D 3.3.0
/// sends every force of a device without actuated rotation through this
/// call, the SDK's delta.3, omega.3 and Falcon included, which have no
/// gripper: the SDK renders the force on them.
#[no_mangle]
pub extern "C" fn dhdSetForceAndGripperForce(fx: f64, fy: f64, fz: f64, _fg: f64, id: c_char) -> c_int {
    set_force([fx, fy, fz], id)
}

/// The force; the torques and the gripper force are ignored.
#[no_mangle]
pub extern "C" fn dhdSetForceAndTorqueAndGripperForce(
    fx: f64,
    fy: f64,
    fz: f64,
    _tx: f64,
    _ty: f64,
    _tz: f64,
    _fg: f64,
    id: c_char,
) -> c_int {
    set_force([fx, fy, fz], id)
}

/// Limits |F| to `f` N; a negative value removes the application's limit
/// (the device's own, `dhdGetMaxForce`, stays).
#[no_mangle]
pub extern "C" fn dhdSetMaxForce(f: f64, id: c_char) -> c_int {
    ret(with_opened(id, |o| {
        if f.is_nan() {
            return Err(DhdError::Invalid);
        }
        o.max_force_n = (f >= 0.0).then_some(f);
        Ok(0)
    }))
}

/// The force limit in effect, N: the application's (`dhdSetMaxForce`) or
/// else the device's specifications record (`max_force_n`: the force the
/// motors give in every direction at the centre).
#[no_mangle]
pub extern "C" fn dhdGetMaxForce(id: c_char) -> f64 {
    let r = with_opened(id, |o| {
        let spec = f64::from(o.device.specs().max_force_n);
        Ok(o.max_force_n.map_or(spec, |m| m.min(spec)))
    });
    r.unwrap_or_else(|e| {
        set_error(e);
        -1.0
    })
}

/// Device time (s) while a device is open, else the host's monotonic time.
#[no_mangle]
pub extern "C" fn dhdGetTime() -> f64 {
    match device(-1) {
        Ok(d) => d.sample().time_s(),
        Err(_) => host_clock().elapsed().as_secs_f64(),
    }
}

/// The host's monotonic clock, µs (the SDK's high-resolution counter).
#[no_mangle]
pub extern "C" fn dhdGetSystemCounter() -> c_ulong {
    c_ulong::try_from(host_clock().elapsed().as_micros()).unwrap_or(c_ulong::MAX)
}

/// Sleeps `sec` seconds (host time).
#[no_mangle]
pub extern "C" fn dhdSleep(sec: f64) {
    if sec.is_finite() && sec > 0.0 {
        std::thread::sleep(Duration::from_secs_f64(sec.min(1e6)));
    }
}

/// Runs `func(arg)` on a new thread (detached); 0, or −1 when the system
/// refuses the thread. `priority` (`DHD_THREAD_PRIORITY_*`) is accepted;
/// the thread runs at the system's default priority.
#[no_mangle]
pub extern "C" fn dhdStartThread(
    func: Option<extern "C" fn(*mut c_void) -> *mut c_void>,
    arg: *mut c_void,
    priority: c_int,
) -> c_int {
    let Some(f) = func else {
        set_error(DhdError::NullArgument);
        return -1;
    };
    if !(0..=2).contains(&priority) {
        set_error(DhdError::Invalid);
        return -1;
    }
    let arg = arg as usize;
    let spawned = std::thread::Builder::new()
        .name("dhdStartThread".into())
        .spawn(move || {
            f(arg as *mut c_void);
        });
    match spawned {
        Ok(_) => 0,
        Err(_) => {
            set_error(DhdError::Error);
            -1
        }
    }
}

/// The rate of the device's state stream, kHz (as the SDK, in kHz).
#[no_mangle]
pub extern "C" fn dhdGetComFreq(id: c_char) -> f64 {
    match device(id) {
        Ok(d) => d.loop_frequency_hz() / 1000.0,
        Err(e) => {
            set_error(e);
            -1.0
        }
    }
}

/// `DHD_COM_MODE_ASYNC`.
#[no_mangle]
pub extern "C" fn dhdGetComMode(id: c_char) -> c_int {
    call(id, |_| Ok(1))
}

/// Nothing to enable (the simulator is a backend, [`LINK_ENV`]).
#[no_mangle]
pub extern "C" fn dhdEnableSimulator(_on: bool) {}

/// Button 0: never pressed (the device has no button); others invalid.
#[no_mangle]
pub extern "C" fn dhdGetButton(index: c_int, id: c_char) -> c_int {
    call(id, |_| {
        if index == 0 {
            Ok(0)
        } else {
            Err(DhdError::InvalidIndex)
        }
    })
}

/// No button pressed (the device has none).
#[no_mangle]
pub extern "C" fn dhdGetButtonMask(_id: c_char) -> c_uint {
    0
}

/// Neither handed: the same device for either hand.
#[no_mangle]
pub extern "C" fn dhdIsLeftHanded(_id: c_char) -> bool {
    false
}

/// No rotating base.
#[no_mangle]
pub extern "C" fn dhdHasBase(_id: c_char) -> bool {
    false
}

/// No wrist.
#[no_mangle]
pub extern "C" fn dhdHasWrist(_id: c_char) -> bool {
    false
}

/// No active wrist.
#[no_mangle]
pub extern "C" fn dhdHasActiveWrist(_id: c_char) -> bool {
    false
}

/// No gripper.
#[no_mangle]
pub extern "C" fn dhdHasGripper(_id: c_char) -> bool {
    false
}

/// No active gripper.
#[no_mangle]
pub extern "C" fn dhdHasActiveGripper(_id: c_char) -> bool {
    false
}

/// The SDK's RESET mode is where a device is calibrated; this device
/// calibrates itself (homing): forces off, then homes if it is not homed.
#[no_mangle]
pub extern "C" fn dhdReset(id: c_char) -> c_int {
    call(id, |d| {
        api(d.enable_force(false))?;
        api(d.calibrate())
    })
}

/// Returns once the device is homed (0), or `DHD_ERROR_TIMEOUT` after
/// `timeout` ms (0: wait as long as homing takes).
#[no_mangle]
pub extern "C" fn dhdWaitForReset(timeout: c_int, id: c_char) -> c_int {
    call(id, |d| {
        let deadline =
            (timeout > 0).then(|| Instant::now() + Duration::from_millis(timeout.unsigned_abs().into()));
        while !d.status().homed {
            if deadline.is_some_and(|t| Instant::now() > t) {
                return Err(DhdError::Timeout);
            }
            d.wait_tick().map_err(|e| code_of(&e))?;
        }
        Ok(0)
    })
}

/// Forces off, motors braked (Idle: zero drive shorts the windings).
#[no_mangle]
pub extern "C" fn dhdStop(id: c_char) -> c_int {
    dhdEnableForce(0, id)
}

/// Brakes on: forces off (the windings are shorted in Idle); off: nothing
/// to release.
#[no_mangle]
pub extern "C" fn dhdSetBrakes(val: c_int, id: c_char) -> c_int {
    if val != 0 {
        dhdEnableForce(0, id)
    } else {
        call(id, |_| Ok(0))
    }
}

/// The status vector: power, connected, started (homed), idle, force,
/// brake, error, gravity, force-off cause.
#[no_mangle]
pub extern "C" fn dhdGetStatus(status: *mut c_int, id: c_char) -> c_int {
    call(id, |d| {
        let s = d.status();
        let gravity = s.state == StateId::Active;
        let cause = if s.faults.contains(&FaultCode::VelocityLimit) {
            2
        } else if s.faults.contains(&FaultCode::LinkLost) {
            3
        } else if s.state == StateId::Fault {
            4
        } else {
            0
        };
        let mut v = [0 as c_int; DHD_MAX_STATUS];
        v[0] = 1;
        v[1] = 1;
        v[2] = c_int::from(s.homed);
        v[4] = c_int::from(s.state == StateId::Idle);
        v[5] = c_int::from(s.state == StateId::Active);
        v[6] = c_int::from(matches!(s.state, StateId::Idle | StateId::Fault));
        v[9] = c_int::from(s.state == StateId::Fault);
        v[10] = c_int::from(gravity);
        v[14] = cause;
        if status.is_null() {
            return Err(DhdError::NullArgument);
        }
        for (i, x) in v.iter().enumerate() {
            // SAFETY: non-null; the SDK's contract is DHD_MAX_STATUS ints.
            unsafe { *status.add(i) = *x };
        }
        Ok(0)
    })
}

/// Gravity compensation on or off.
#[no_mangle]
pub extern "C" fn dhdSetGravityCompensation(val: c_int, id: c_char) -> c_int {
    call(id, |d| api(d.set_gravity_compensation(val != 0)))
}

/// The identity: "the identity matrix is returned for devices that do not
/// support orientations" (SDK reference, dhdGetOrientationFrame).
#[no_mangle]
pub extern "C" fn dhdGetOrientationFrame(matrix: *mut [f64; 3], id: c_char) -> c_int {
    call(id, |_| write_matrix(matrix, &Matrix3::identity()))
}

/// The position and the identity frame (as [`dhdGetOrientationFrame`]).
#[no_mangle]
pub extern "C" fn dhdGetPositionAndOrientationFrame(
    px: *mut f64,
    py: *mut f64,
    pz: *mut f64,
    matrix: *mut [f64; 3],
    id: c_char,
) -> c_int {
    call(id, |d| {
        write_matrix(matrix, &Matrix3::identity())?;
        write3([px, py, pz], position(d))
    })
}

/// 0: the device's frame is as it stands (its base angle is fixed).
#[no_mangle]
pub extern "C" fn dhdGetDeviceAngleRad(angle: *mut f64, id: c_char) -> c_int {
    call(id, |_| write1(angle, 0.0))
}

/// 0 (as [`dhdGetDeviceAngleRad`]).
#[no_mangle]
pub extern "C" fn dhdGetDeviceAngleDeg(angle: *mut f64, id: c_char) -> c_int {
    dhdGetDeviceAngleRad(angle, id)
}

/// Accepts 0 (the frame as it stands); any other angle is not available
/// (the device's frame is fixed to its base).
#[no_mangle]
pub extern "C" fn dhdSetDeviceAngleRad(angle: f64, id: c_char) -> c_int {
    call(id, |_| {
        if angle == 0.0 {
            Ok(0)
        } else {
            Err(DhdError::NotAvailable)
        }
    })
}

/// As [`dhdSetDeviceAngleRad`].
#[no_mangle]
pub extern "C" fn dhdSetDeviceAngleDeg(angle: f64, id: c_char) -> c_int {
    dhdSetDeviceAngleRad(angle, id)
}

/// True when a byte is waiting on standard input (a terminal in canonical
/// mode delivers a line at a time).
#[no_mangle]
pub extern "C" fn dhdKbHit() -> bool {
    let mut fd = libc::pollfd {
        fd: 0,
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one valid pollfd, no timeout.
    let n = unsafe { libc::poll(&mut fd, 1, 0) };
    n > 0 && fd.revents & libc::POLLIN != 0
}

/// Reads one byte from standard input (waits for it); 0 at its end.
#[no_mangle]
pub extern "C" fn dhdKbGet() -> c_char {
    let mut b = [0u8; 1];
    // SAFETY: reading one byte into a valid buffer.
    let n = unsafe { libc::read(0, b.as_mut_ptr().cast(), 1) };
    if n == 1 {
        b[0] as c_char
    } else {
        0
    }
}
