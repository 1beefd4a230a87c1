//! `libdhd.so` (and `libdrd.so`): the Force Dimension haptic SDK's C API
//! (SDK 3.17.5: `include/dhdc.h`, `include/drdc.h`) over the delta-haptics
//! host API ([`delta_api::Device`]). Every function the SDK's headers
//! declare is exported; those for hardware this 3-DOF Delta lacks fail with
//! `DHD_ERROR_NOT_AVAILABLE` ([`unavailable`]). `docs/applications-sdk.md`
//! lists which is which and how to build a CHAI3D application.
//!
//! * One device (ID 0), opened on the backend named by the environment
//!   variable [`LINK_ENV`] (`sim` by default, `sim:hand`, `qemu`,
//!   `serial:PATH[@BAUD]`). The first open homes it (its encoders are
//!   incremental: positions mean nothing before); `dhdClose` switches the
//!   forces off and keeps the session, so a later open in the same process
//!   (CHAI3D's device handler opens twice) finds it homed at once. The
//!   session ends at process exit.
//! * Forces are off until `dhdEnableForce(DHD_ON)` (the device's
//!   force-command mode: gravity compensation plus the application's
//!   force).
//! * The SDK's conventions: 0 (or `DHD_MOTOR_SATURATED` from the force
//!   setters) on success, −1 with the thread's last error set; metres,
//!   m/s, newtons, seconds; positions about the centre of the workspace.
//! * `dhdGetTime` is the device's clock (its tick time, s) while a device
//!   is open, so a loop of "1 s" is one second of device time on a
//!   simulator too; without a device it is the host's monotonic clock.
//!
//! The SDK documentation cited in the doc comments: the SDK 3.17
//! reference (`doc/` of `sdk-3.17.1-linux-x86_64-gcc.tar.gz`,
//! forcedimension.com/downloads/sdk) and its adaptation for the SDK's
//! Python bindings (forcedimension-core-python-docs.readthedocs.io,
//! "DHD Reference", "DRD Reference").
//!
//! FFI: the functions take raw pointers from C; each one is checked for
//! null before it is written (`DHD_ERROR_NULL_ARGUMENT`).
#![allow(unsafe_code, non_snake_case, clippy::not_unsafe_ptr_arg_deref)]

pub mod drd;
pub mod expert;
pub mod model;
pub mod standard;
pub mod unavailable;

pub use drd::*;
pub use expert::*;
pub use standard::*;
pub use unavailable::*;

use std::cell::Cell;
use std::ffi::CStr;
use std::os::raw::{c_char, c_int};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, Once};

use delta_api::{ApiError, Device, LinkError};

/// The environment variable that chooses the backend: `sim` (default),
/// `sim:hand`, `qemu`, `serial:PATH[@BAUD]`.
pub const LINK_ENV: &str = "DELTA_HAPTICS_LINK";

/// The SDK version reported: the headers' (3.17.5).
pub const SDK_VERSION: [c_int; 4] = [3, 17, 5, 0];

/// `DHD_DEVICE_FALCON`, the type this device reports (see
/// [`standard::dhdGetSystemType`]).
pub const DHD_DEVICE_FALCON: c_int = 60;
/// `DHD_DEVICE_DELTA3` (opened by type as well: the device is a Delta).
pub const DHD_DEVICE_DELTA3: c_int = 63;

const DHD_MOTOR_SATURATED: c_int = 2;
const DHD_MAX_DOF: usize = 8;

/// The SDK's error codes (`dhdErrorGetLast`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum DhdError {
    /// `DHD_NO_ERROR`.
    NoError = 0,
    /// `DHD_ERROR`.
    Error = 1,
    /// `DHD_ERROR_COM`.
    Com = 2,
    /// `DHD_ERROR_NO_DEVICE_FOUND`.
    NoDeviceFound = 5,
    /// `DHD_ERROR_NOT_AVAILABLE`.
    NotAvailable = 6,
    /// `DHD_ERROR_TIMEOUT`.
    Timeout = 7,
    /// `DHD_ERROR_GEOMETRY`: the device's geometric model has no answer
    /// (outside the reachable set, singular).
    Geometry = 8,
    /// `DHD_ERROR_EXPERT_MODE_DISABLED`.
    ExpertModeDisabled = 9,
    /// `DHD_ERROR_DEVICE_NOT_READY`.
    DeviceNotReady = 12,
    /// `DHD_ERROR_CONFIGURATION`.
    Configuration = 14,
    /// `DHD_ERROR_INVALID_INDEX`.
    InvalidIndex = 15,
    /// `DHD_ERROR_NULL_ARGUMENT`.
    NullArgument = 17,
    /// `DHD_ERROR_DEVICE_IN_USE`.
    DeviceInUse = 20,
    /// `DHD_ERROR_INVALID`.
    Invalid = 21,
    /// `DHD_ERROR_NO_REGULATION`.
    NoRegulation = 22,
}

const ERROR_STRINGS: [&CStr; 23] = [
    c"no error",
    c"undocumented error",
    c"communication error between the host and the device",
    c"the device controller is busy",
    c"no driver found",
    c"no device found",
    c"the command or feature is not available for this device",
    c"operation timed out",
    c"an error occurred within the device geometric model",
    c"the command or feature is not available because expert mode is disabled",
    c"the command or feature is not implemented",
    c"out of memory",
    c"the command or feature is not available because the device is not ready",
    c"the file could not be found",
    c"the device configuration is invalid",
    c"the device index used is not valid",
    c"the command or feature is deprecated",
    c"a function argument is null",
    c"redundant encoder integrity test failed",
    c"the command or feature is not enabled for this device",
    c"the device is already in use",
    c"the parameter is invalid",
    c"the position regulation is not running",
];

thread_local! {
    static LAST_ERROR: Cell<c_int> = const { Cell::new(0) };
}

fn set_error(e: DhdError) {
    LAST_ERROR.with(|c| c.set(e as c_int));
}

/// Sets `DHD_ERROR_NOT_AVAILABLE` (for [`unavailable`]).
pub fn not_available() {
    set_error(DhdError::NotAvailable);
}

fn code_of(e: &ApiError) -> DhdError {
    match e {
        ApiError::Spec { .. } | ApiError::Protocol { .. } => DhdError::Configuration,
        ApiError::Link(LinkError::Open { .. } | LinkError::NoAnswer { .. }) => DhdError::NoDeviceFound,
        ApiError::Link(_) => DhdError::Com,
        ApiError::Timeout { .. } => DhdError::Timeout,
        ApiError::Fault { .. } | ApiError::Refused { .. } => DhdError::DeviceNotReady,
        ApiError::Input(_) | ApiError::SceneRefused { .. } => DhdError::Invalid,
        _ => DhdError::Com,
    }
}

/// Expert mode (`dhdEnableExpertMode`): process-wide, as in the SDK.
static EXPERT: AtomicBool = AtomicBool::new(false);

fn expert() -> bool {
    EXPERT.load(Ordering::Relaxed)
}

/// The session with the device and what the SDK keeps per device.
struct Opened {
    device: Arc<Device>,
    /// The backend it was opened on (the value of [`LINK_ENV`]).
    link: String,
    /// The application has it open (false: closed by `dhdClose`, session
    /// kept for the next open).
    open: bool,
    force_on: bool,
    /// `dhdSetMaxForce`'s limit, N (None: the device's own).
    max_force_n: Option<f64>,
    /// `dhdSetVelocityThreshold`'s value, mm/s.
    velocity_threshold_mm_s: u32,
    /// `dhdSetWatchdog`'s value, units of 125 µs (0: off).
    watchdog_125us: u8,
    /// The DRD regulation (its thread), when running.
    regulation: Option<drd::Regulation>,
    /// The DRD settings.
    drd: drd::Settings,
}

fn state() -> MutexGuard<'static, Option<Opened>> {
    static STATE: Mutex<Option<Opened>> = Mutex::new(None);
    STATE.lock().unwrap_or_else(|p| p.into_inner())
}

fn check_id(id: c_char) -> Result<(), DhdError> {
    if id == -1 || id == 0 {
        Ok(())
    } else {
        Err(DhdError::InvalidIndex)
    }
}

/// The open device for `id` (−1 or 0), else the error.
fn device(id: c_char) -> Result<Arc<Device>, DhdError> {
    check_id(id)?;
    match state().as_ref() {
        Some(o) if o.open => Ok(Arc::clone(&o.device)),
        _ => Err(DhdError::NoDeviceFound),
    }
}

/// Runs `f` on the open device's state (the lock held: nothing in `f`
/// may wait for the device).
fn with_opened<R>(id: c_char, f: impl FnOnce(&mut Opened) -> Result<R, DhdError>) -> Result<R, DhdError> {
    check_id(id)?;
    match state().as_mut() {
        Some(o) if o.open => f(o),
        _ => Err(DhdError::NoDeviceFound),
    }
}

/// Runs `f` on the open device; −1 with the error on failure.
fn call(id: c_char, f: impl FnOnce(&Device) -> Result<c_int, DhdError>) -> c_int {
    ret(device(id).and_then(|d| f(&d)))
}

/// The SDK's return of a result: the value, or −1 with the error set.
fn ret(r: Result<c_int, DhdError>) -> c_int {
    r.unwrap_or_else(|e| {
        set_error(e);
        -1
    })
}

fn api(r: Result<(), ApiError>) -> Result<c_int, DhdError> {
    r.map(|()| 0).map_err(|e| code_of(&e))
}

fn write3<T: Copy>(p: [*mut T; 3], v: [T; 3]) -> Result<c_int, DhdError> {
    if p.iter().any(|q| q.is_null()) {
        return Err(DhdError::NullArgument);
    }
    for (q, x) in p.iter().zip(v) {
        // SAFETY: checked non-null; the caller passes writable values.
        unsafe { **q = x };
    }
    Ok(0)
}

/// Writes `v` to the caller's `p` (`NullArgument` if it is null).
fn write1<T>(p: *mut T, v: T) -> Result<c_int, DhdError> {
    if p.is_null() {
        return Err(DhdError::NullArgument);
    }
    // SAFETY: checked non-null; the caller passes a writable value.
    unsafe { *p = v };
    Ok(0)
}

/// Writes the `mask`ed entries of `v` (entries past `v`'s end: 0) to the
/// caller's `DHD_MAX_DOF` array `p`; the unmasked ones are left as they are.
fn write_dof<T: Copy + Default>(p: *mut T, mask: u8, v: &[T]) -> Result<c_int, DhdError> {
    if p.is_null() {
        return Err(DhdError::NullArgument);
    }
    for i in 0..DHD_MAX_DOF {
        if mask & (1 << i) != 0 {
            let x = v.get(i).copied().unwrap_or_default();
            // SAFETY: non-null; the SDK's contract is an array of DHD_MAX_DOF values.
            unsafe { *p.add(i) = x };
        }
    }
    Ok(0)
}

/// Reads the first three entries of the caller's `DHD_MAX_DOF` array.
fn read3<T: Copy>(p: *const T) -> Result<[T; 3], DhdError> {
    if p.is_null() {
        return Err(DhdError::NullArgument);
    }
    // SAFETY: non-null; the SDK's contract is an array of DHD_MAX_DOF values.
    Ok([0, 1, 2].map(|i| unsafe { *p.add(i) }))
}

/// Writes a 3×3 matrix (row-major, the SDK's `double[3][3]`).
fn write_matrix(p: *mut [f64; 3], m: &delta_core::nalgebra::Matrix3<f64>) -> Result<c_int, DhdError> {
    if p.is_null() {
        return Err(DhdError::NullArgument);
    }
    for r in 0..3 {
        // SAFETY: non-null; the SDK's contract is a double[3][3].
        unsafe { *p.add(r) = [m[(r, 0)], m[(r, 1)], m[(r, 2)]] };
    }
    Ok(0)
}

/// Closes whatever session is left at process exit (registered once).
extern "C" fn close_at_exit() {
    let parked = state().take();
    if let Some(mut o) = parked {
        if let Some(r) = o.regulation.take() {
            r.stop();
        }
        if let Ok(d) = Arc::try_unwrap(o.device) {
            let _ = d.close();
        }
    }
}

fn open_device() -> c_int {
    let link = std::env::var(LINK_ENV).unwrap_or_else(|_| "sim".into());
    {
        let mut g = state();
        match g.as_mut() {
            Some(o) if o.open => {
                set_error(DhdError::DeviceInUse);
                return -1;
            }
            // The session of an earlier open, on the same link and alive.
            Some(o) if o.link == link && o.device.status().state != delta_proto::StateId::Fault => {
                o.open = true;
                o.force_on = o.device.is_active();
                return 0;
            }
            _ => {}
        }
        // A parked session on another link (or faulted) ends here.
        if let Some(old) = g.take() {
            if let Ok(d) = Arc::try_unwrap(old.device) {
                let _ = d.close();
            }
        }
    }
    let opened = Device::open(&link).and_then(|d| d.calibrate().map(|()| d));
    match opened {
        Ok(device) => {
            static AT_EXIT: Once = Once::new();
            // SAFETY: registering a plain extern "C" function.
            AT_EXIT.call_once(|| unsafe {
                libc::atexit(close_at_exit);
            });
            *state() = Some(Opened {
                device: Arc::new(device),
                link,
                open: true,
                force_on: false,
                max_force_n: None,
                velocity_threshold_mm_s: expert::VELOCITY_THRESHOLD_DEFAULT_MM_S,
                watchdog_125us: expert::WATCHDOG_DEFAULT_125US,
                regulation: None,
                drd: drd::Settings::default(),
            });
            0
        }
        Err(e) => {
            eprintln!("dhdOpen: {LINK_ENV}={link}: {e}");
            set_error(code_of(&e));
            -1
        }
    }
}

/// Ends the application's use of the device: the DRD regulation stops,
/// forces off; the session is kept for a later open in this process.
fn close_device(id: c_char) -> c_int {
    if let Err(e) = check_id(id) {
        set_error(e);
        return -1;
    }
    let taken = {
        let mut g = state();
        match g.as_mut() {
            Some(o) if o.open => {
                o.open = false;
                o.force_on = false;
                Some((Arc::clone(&o.device), o.regulation.take()))
            }
            _ => None,
        }
    };
    let Some((device, regulation)) = taken else {
        set_error(DhdError::NoDeviceFound);
        return -1;
    };
    if let Some(r) = regulation {
        r.stop();
    }
    if std::env::var_os(STATS_ENV).is_some() {
        report_stats(&device);
    }
    ret(api(device.enable_force(false)))
}

/// Set (to anything) to have `dhdClose` print the session's round trip
/// and the I/O thread's priority to stderr (`docs/applications-sdk.md`,
/// the load measurement).
pub const STATS_ENV: &str = "DELTA_HAPTICS_STATS";

fn report_stats(device: &Device) {
    match device.latency_since_open() {
        Some(l) => eprintln!(
            "delta-haptics stats: round trip of {} force commands: median {:.3} ms, p99 {:.3} ms, max {:.3} ms",
            l.count,
            l.median_s * 1e3,
            l.p99_s * 1e3,
            l.max_s * 1e3
        ),
        None => eprintln!("delta-haptics stats: no force command was echoed"),
    }
}
