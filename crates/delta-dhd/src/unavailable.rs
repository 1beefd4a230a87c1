//! The functions of the Force Dimension SDK this device does not provide:
//! each fails with `DHD_ERROR_NOT_AVAILABLE` (a negative or neutral return
//! of the SDK's type), as on the SDK's own 3-DOF devices. The list is
//! every `dhd*`/`drd*` function the `forcedimension_core` 1.0.0 bindings
//! bind that `lib.rs` does not implement.
#![allow(non_snake_case)]

use std::os::raw::{c_char, c_int};

use crate::not_available;

#[no_mangle]
pub extern "C" fn dhdCheckControllerMemory(_a0: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdConfigAngularVelocity(_a0: c_int, _a1: c_int, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdConfigGripperVelocity(_a0: c_int, _a1: c_int, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdConfigLinearVelocity(_a0: c_int, _a1: c_int, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdControllerSetDevice(_a0: c_int, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdDeltaEncoderToPosition(
    _a0: c_int,
    _a1: c_int,
    _a2: c_int,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: *mut f64,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdDeltaEncodersToJointAngles(
    _a0: c_int,
    _a1: c_int,
    _a2: c_int,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: *mut f64,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdDeltaForceToMotor(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: c_int,
    _a4: c_int,
    _a5: c_int,
    _a6: *mut u16,
    _a7: *mut u16,
    _a8: *mut u16,
    _a9: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdDeltaGravityJointTorques(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: *mut f64,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdDeltaJointAnglesToEncoders(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: *mut c_int,
    _a4: *mut c_int,
    _a5: *mut c_int,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdDeltaJointAnglesToJacobian(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: *mut f64,
    _a4: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdDeltaJointTorquesExtrema(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdDeltaMotorToForce(
    _a0: u16,
    _a1: u16,
    _a2: u16,
    _a3: c_int,
    _a4: c_int,
    _a5: c_int,
    _a6: *mut f64,
    _a7: *mut f64,
    _a8: *mut f64,
    _a9: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdDeltaPositionToEncoder(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: *mut c_int,
    _a4: *mut c_int,
    _a5: *mut c_int,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdEmulateButton(_a0: u8, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdEnableGripperForce(_a0: u8, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetAngularVelocityDeg(
    _a0: *mut f64,
    _a1: *mut f64,
    _a2: *mut f64,
    _a3: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetAngularVelocityRad(
    _a0: *mut f64,
    _a1: *mut f64,
    _a2: *mut f64,
    _a3: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetBaseAngleXDeg(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetBaseAngleXRad(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetBaseAngleZDeg(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetBaseAngleZRad(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetComponentVersionStr(_a0: u32, _a1: *mut c_char, _a2: usize, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetDeltaEncoders(
    _a0: *mut c_int,
    _a1: *mut c_int,
    _a2: *mut c_int,
    _a3: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetDeltaJacobian(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetDeltaJointAngles(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetDeviceAngleDeg(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetDeviceAngleRad(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetEffectorMass(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetEncRange(_a0: *mut c_int, _a1: *mut c_int, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetEncVelocities(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetEncoder(_a0: c_int, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetForceAndTorque(
    _a0: *mut f64,
    _a1: *mut f64,
    _a2: *mut f64,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: *mut f64,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetForceAndTorqueAndGripperForce(
    _a0: *mut f64,
    _a1: *mut f64,
    _a2: *mut f64,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: *mut f64,
    _a6: *mut f64,
    _a7: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetGripperAngleDeg(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetGripperAngleRad(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetGripperAngularVelocityDeg(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetGripperAngularVelocityRad(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetGripperEncoder(_a0: *mut c_int, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetGripperFingerPos(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetGripperGap(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetGripperLinearVelocity(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetGripperThumbPos(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetJointAngleRange(_a0: *mut f64, _a1: *mut f64, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetJointAngles(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetJointVelocities(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetMaxGripperForce(_a0: c_char) -> f64 {
    not_available();
    -1.0
}

#[no_mangle]
pub extern "C" fn dhdGetMaxTorque(_a0: c_char) -> f64 {
    not_available();
    -1.0
}

#[no_mangle]
pub extern "C" fn dhdGetOrientationDeg(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetOrientationFrame(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetOrientationRad(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetPositionAndOrientationDeg(
    _a0: *mut f64,
    _a1: *mut f64,
    _a2: *mut f64,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: *mut f64,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetPositionAndOrientationFrame(
    _a0: *mut f64,
    _a1: *mut f64,
    _a2: *mut f64,
    _a3: *mut f64,
    _a4: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetPositionAndOrientationRad(
    _a0: *mut f64,
    _a1: *mut f64,
    _a2: *mut f64,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: *mut f64,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetWatchdog(_a0: *mut u8, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetWristEncoders(
    _a0: *mut c_int,
    _a1: *mut c_int,
    _a2: *mut c_int,
    _a3: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetWristJacobian(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGetWristJointAngles(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGripperAngleRadToEncoder(_a0: f64, _a1: *mut c_int, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGripperEncoderToAngleRad(_a0: c_int, _a1: *mut f64, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGripperEncoderToGap(_a0: c_int, _a1: *mut f64, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGripperForceToMotor(_a0: f64, _a1: *mut u16, _a2: *mut c_int, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGripperGapToEncoder(_a0: f64, _a1: *mut c_int, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdGripperMotorToForce(_a0: u16, _a1: *mut f64, _a2: *mut c_int, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdJointAnglesToGravityJointTorques(
    _a0: *mut f64,
    _a1: *mut f64,
    _a2: u8,
    _a3: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdJointAnglesToInertiaMatrix(_a0: *mut f64, _a1: *mut f64, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdPreloadMot(_a0: *mut u16, _a1: u8, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdPreset(_a0: *mut c_int, _a1: u8, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdReadConfigFromFile(_a0: *mut c_char, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdReset(_a0: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetBaseAngleXDeg(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetBaseAngleXRad(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetBaseAngleZDeg(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetBaseAngleZRad(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetBrk(_a0: u8, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetComMode(_a0: c_int, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetDeltaJointTorques(_a0: f64, _a1: f64, _a2: f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetDeltaMotor(_a0: u16, _a1: u16, _a2: u16, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetDeviceAngleDeg(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetDeviceAngleRad(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetEffectorMass(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetForceAndGripperForce(_a0: f64, _a1: f64, _a2: f64, _a3: f64, _a4: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetForceAndWristJointTorques(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: f64,
    _a4: f64,
    _a5: f64,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetForceAndWristJointTorquesAndGripperForce(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: f64,
    _a4: f64,
    _a5: f64,
    _a6: f64,
    _a7: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetGripperMotor(_a0: u16, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetJointTorques(_a0: *mut f64, _a1: u8, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetMaxGripperForce(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetMaxTorque(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetMot(_a0: *mut u16, _a1: u8, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetMotor(_a0: c_int, _a1: u16, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetOutput(_a0: u32, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetStandardGravity(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetTimeGuard(_a0: c_int, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetVibration(_a0: f64, _a1: f64, _a2: c_int, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetWatchdog(_a0: u8, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetWristJointTorques(_a0: f64, _a1: f64, _a2: f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdSetWristMotor(_a0: u16, _a1: u16, _a2: u16, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdUpdateEncoders(_a0: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdWaitForReset(_a0: c_int, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdWristEncoderToOrientation(
    _a0: c_int,
    _a1: c_int,
    _a2: c_int,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: *mut f64,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdWristEncodersToJointAngles(
    _a0: c_int,
    _a1: c_int,
    _a2: c_int,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: *mut f64,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdWristGravityJointTorques(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: *mut f64,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdWristJointAnglesToEncoders(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: *mut c_int,
    _a4: *mut c_int,
    _a5: *mut c_int,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdWristJointAnglesToJacobian(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: *mut f64,
    _a4: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdWristJointTorquesExtrema(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdWristMotorToTorque(
    _a0: u16,
    _a1: u16,
    _a2: u16,
    _a3: c_int,
    _a4: c_int,
    _a5: c_int,
    _a6: *mut f64,
    _a7: *mut f64,
    _a8: *mut f64,
    _a9: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdWristOrientationToEncoder(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: *mut c_int,
    _a4: *mut c_int,
    _a5: *mut c_int,
    _a6: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn dhdWristTorqueToMotor(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: c_int,
    _a4: c_int,
    _a5: c_int,
    _a6: *mut u16,
    _a7: *mut u16,
    _a8: *mut u16,
    _a9: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdEnableFilter(_a0: u8, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdGetEncDGain(_a0: c_char) -> f64 {
    not_available();
    -1.0
}

#[no_mangle]
pub extern "C" fn drdGetEncIGain(_a0: c_char) -> f64 {
    not_available();
    -1.0
}

#[no_mangle]
pub extern "C" fn drdGetEncMoveParam(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdGetEncPGain(_a0: c_char) -> f64 {
    not_available();
    -1.0
}

#[no_mangle]
pub extern "C" fn drdGetEncTrackParam(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdGetGripMoveParam(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdGetGripTrackParam(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdGetMotRatioMax(_a0: c_char) -> f64 {
    not_available();
    -1.0
}

#[no_mangle]
pub extern "C" fn drdGetPosMoveParam(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdGetPosTrackParam(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdGetPositionAndOrientation(
    _a0: *mut f64,
    _a1: *mut f64,
    _a2: *mut f64,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: *mut f64,
    _a6: *mut f64,
    _a7: *mut f64,
    _a8: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdGetPriorities(_a0: *mut c_int, _a1: *mut c_int, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdGetRotMoveParam(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdGetRotTrackParam(_a0: *mut f64, _a1: *mut f64, _a2: *mut f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdGetVelocity(
    _a0: *mut f64,
    _a1: *mut f64,
    _a2: *mut f64,
    _a3: *mut f64,
    _a4: *mut f64,
    _a5: *mut f64,
    _a6: *mut f64,
    _a7: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdIsFiltering(_a0: c_char) -> bool {
    not_available();
    false
}

#[no_mangle]
pub extern "C" fn drdLock(_a0: u8, _a1: u8, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdMoveTo(_a0: *mut f64, _a1: u8, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdMoveToAllEnc(_a0: *mut c_int, _a1: u8, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdMoveToEnc(_a0: c_int, _a1: c_int, _a2: c_int, _a3: u8, _a4: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdMoveToGrip(_a0: f64, _a1: u8, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdMoveToRot(_a0: f64, _a1: f64, _a2: f64, _a3: u8, _a4: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdRegulateGrip(_a0: u8, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdRegulatePos(_a0: u8, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdRegulateRot(_a0: u8, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetEncDGain(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetEncIGain(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetEncMoveParam(_a0: f64, _a1: f64, _a2: f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetEncPGain(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetEncTrackParam(_a0: f64, _a1: f64, _a2: f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetForceAndTorqueAndGripperForce(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: f64,
    _a4: f64,
    _a5: f64,
    _a6: f64,
    _a7: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetForceAndWristJointTorquesAndGripperForce(
    _a0: f64,
    _a1: f64,
    _a2: f64,
    _a3: f64,
    _a4: f64,
    _a5: f64,
    _a6: f64,
    _a7: c_char,
) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetGripMoveParam(_a0: f64, _a1: f64, _a2: f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetGripTrackParam(_a0: f64, _a1: f64, _a2: f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetMotRatioMax(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetPosMoveParam(_a0: f64, _a1: f64, _a2: f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetPosTrackParam(_a0: f64, _a1: f64, _a2: f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetPriorities(_a0: c_int, _a1: c_int, _a2: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetRotMoveParam(_a0: f64, _a1: f64, _a2: f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdSetRotTrackParam(_a0: f64, _a1: f64, _a2: f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdTrack(_a0: *mut f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdTrackAllEnc(_a0: *mut c_int, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdTrackEnc(_a0: c_int, _a1: c_int, _a2: c_int, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdTrackGrip(_a0: f64, _a1: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdTrackPos(_a0: f64, _a1: f64, _a2: f64, _a3: c_char) -> c_int {
    not_available();
    -1
}

#[no_mangle]
pub extern "C" fn drdTrackRot(_a0: f64, _a1: f64, _a2: f64, _a3: c_char) -> c_int {
    not_available();
    -1
}
