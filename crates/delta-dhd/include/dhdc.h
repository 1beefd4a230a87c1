/*
 * dhdc.h: the delta-haptics C library, compatible with the Force Dimension
 * haptic SDK (DHD and DRD APIs, SDK version 3.17), written for this project
 * from the SDK's documented signatures. Link with -ldhd (or -ldrd: the same
 * library under the name of the SDK's robotic library).
 *
 * Units as in the SDK: metres, m/s, newtons, seconds. Positions are in the
 * SDK's convention: the origin at the centre of the workspace (the device's
 * home position), X, Y as the device's base frame, Z up.
 *
 * Return values as in the SDK: 0 (or a positive flag such as
 * DHD_MOTOR_SATURATED) on success, -1 on failure with the error given by
 * dhdErrorGetLast() (per thread). Functions for hardware this 3-DOF device
 * lacks (wrist, gripper, buttons beyond 0, expert motor access, the rest of
 * the DRD API) fail with DHD_ERROR_NOT_AVAILABLE, as on the SDK's own
 * 3-DOF devices.
 *
 * The backend is chosen by the environment variable DELTA_HAPTICS_LINK:
 * sim (default: the simulator in-process, real time), sim:hand, qemu,
 * serial:PATH[@BAUD].
 *
 * In C++ the trailing device-ID argument (and the SDK's other documented
 * defaults) may be left out, exactly as with the SDK's own header:
 * dhdGetPosition(&x, &y, &z). In C every argument is passed (ID -1 is the
 * default device).
 */
#ifndef DELTA_HAPTICS_DHDC_H
#define DELTA_HAPTICS_DHDC_H

#include <stddef.h>
#include <stdint.h>
#ifndef __cplusplus
#include <stdbool.h>
#endif

#ifdef __cplusplus
#define DHD_DEFAULT(value) = value
#define DHD_API extern "C"
#else
#define DHD_DEFAULT(value)
#define DHD_API extern
#endif

/* Generic */
#define DHD_ON 1
#define DHD_OFF 0
#define DHD_MAX_DEVICE 4
#define DHD_MAX_DOF 8
#define DHD_MAX_BUTTONS 32
#define DHD_MAX_STATUS 17
#define DHD_TIMEGUARD 1
#define DHD_MOTOR_SATURATED 2

/* Device types (dhdGetSystemType): this device reports DHD_DEVICE_DELTA3. */
#define DHD_DEVICE_NONE 0
#define DHD_DEVICE_DELTA3 63
#define DHD_DEVICE_OMEGA3 33
#define DHD_DEVICE_OMEGA33 34
#define DHD_DEVICE_OMEGA33_LEFT 36
#define DHD_DEVICE_OMEGA331 35
#define DHD_DEVICE_OMEGA331_LEFT 37
#define DHD_DEVICE_FALCON 60
#define DHD_DEVICE_CONTROLLER 81
#define DHD_DEVICE_CONTROLLER_HR 82
#define DHD_DEVICE_CUSTOM 91
#define DHD_DEVICE_SIGMA331 104
#define DHD_DEVICE_SIGMA331_LEFT 105
#define DHD_DEVICE_SIGMA33P 106
#define DHD_DEVICE_SIGMA33P_LEFT 107
#define DHD_DEVICE_LAMBDA331 108
#define DHD_DEVICE_LAMBDA331_LEFT 109

/* Status indices (dhdGetStatus) */
#define DHD_STATUS_POWER 0
#define DHD_STATUS_CONNECTED 1
#define DHD_STATUS_STARTED 2
#define DHD_STATUS_RESET 3
#define DHD_STATUS_IDLE 4
#define DHD_STATUS_FORCE 5
#define DHD_STATUS_BRAKE 6
#define DHD_STATUS_TORQUE 7
#define DHD_STATUS_WRIST_DETECTED 8
#define DHD_STATUS_ERROR 9
#define DHD_STATUS_GRAVITY 10
#define DHD_STATUS_TIMEGUARD 11
#define DHD_STATUS_WRIST_INIT 12
#define DHD_STATUS_REDUNDANCY 13
#define DHD_STATUS_FORCEOFFCAUSE 14
#define DHD_STATUS_LOCKS 15
#define DHD_STATUS_AXISCHECKED 16

/* Force-off causes (status[DHD_STATUS_FORCEOFFCAUSE]) */
#define DHD_FORCEOFF_NONE 0
#define DHD_FORCEOFF_BUTTON 1
#define DHD_FORCEOFF_VELOCITY 2
#define DHD_FORCEOFF_WATCHDOG 3
#define DHD_FORCEOFF_SOFTWARE 4
#define DHD_FORCEOFF_USBDISCN 5
#define DHD_FORCEOFF_DEADMAN 6

/* Communication modes (dhdGetComMode) */
#define DHD_COM_MODE_SYNC 0
#define DHD_COM_MODE_ASYNC 1
#define DHD_COM_MODE_VIRTUAL 3
#define DHD_COM_MODE_NETWORK 4

/* Errors (dhdErrorGetLast) */
#define DHD_NO_ERROR 0
#define DHD_ERROR 1
#define DHD_ERROR_COM 2
#define DHD_ERROR_DHC_BUSY 3
#define DHD_ERROR_NO_DRIVER_FOUND 4
#define DHD_ERROR_NO_DEVICE_FOUND 5
#define DHD_ERROR_NOT_AVAILABLE 6
#define DHD_ERROR_TIMEOUT 7
#define DHD_ERROR_GEOMETRY 8
#define DHD_ERROR_EXPERT_MODE_DISABLED 9
#define DHD_ERROR_NOT_IMPLEMENTED 10
#define DHD_ERROR_OUT_OF_MEMORY 11
#define DHD_ERROR_DEVICE_NOT_READY 12
#define DHD_ERROR_FILE_NOT_FOUND 13
#define DHD_ERROR_CONFIGURATION 14
#define DHD_ERROR_INVALID_INDEX 15
#define DHD_ERROR_DEPRECATED 16
#define DHD_ERROR_NULL_ARGUMENT 17
#define DHD_ERROR_REDUNDANT_FAIL 18
#define DHD_ERROR_NOT_ENABLED 19
#define DHD_ERROR_DEVICE_IN_USE 20
#define DHD_ERROR_INVALID 21
#define DHD_ERROR_NO_REGULATION 22

/* The functions (DHD and DRD), alphabetically. Parameters named aN are
 * those of functions this device does not provide (they fail with
 * DHD_ERROR_NOT_AVAILABLE). */
DHD_API int dhdCheckControllerMemory(char ID DHD_DEFAULT(-1));
DHD_API int dhdClose(char ID DHD_DEFAULT(-1));
DHD_API int dhdConfigAngularVelocity(int a0, int a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdConfigGripperVelocity(int a0, int a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdConfigLinearVelocity(int a0, int a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdControllerSetDevice(int a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdDeltaEncoderToPosition(int a0, int a1, int a2, double * a3, double * a4, double * a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdDeltaEncodersToJointAngles(int a0, int a1, int a2, double * a3, double * a4, double * a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdDeltaForceToMotor(double a0, double a1, double a2, int a3, int a4, int a5, unsigned short * a6, unsigned short * a7, unsigned short * a8, char ID DHD_DEFAULT(-1));
DHD_API int dhdDeltaGravityJointTorques(double a0, double a1, double a2, double * a3, double * a4, double * a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdDeltaJointAnglesToEncoders(double a0, double a1, double a2, int * a3, int * a4, int * a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdDeltaJointAnglesToJacobian(double a0, double a1, double a2, double * a3, char ID DHD_DEFAULT(-1));
DHD_API int dhdDeltaJointTorquesExtrema(double a0, double a1, double a2, double * a3, double * a4, char ID DHD_DEFAULT(-1));
DHD_API int dhdDeltaMotorToForce(unsigned short a0, unsigned short a1, unsigned short a2, int a3, int a4, int a5, double * a6, double * a7, double * a8, char ID DHD_DEFAULT(-1));
DHD_API int dhdDeltaPositionToEncoder(double a0, double a1, double a2, int * a3, int * a4, int * a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdDisableExpertMode(void);
DHD_API int dhdEmulateButton(bool a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdEnableExpertMode(void);
DHD_API int dhdEnableForce(unsigned char val, char ID DHD_DEFAULT(-1));
DHD_API int dhdEnableGripperForce(bool a0, char ID DHD_DEFAULT(-1));
DHD_API void dhdEnableSimulator(bool on);
DHD_API int dhdErrorGetLast(void);
DHD_API const char * dhdErrorGetLastStr(void);
DHD_API const char *dhdErrorGetStr(int error);
DHD_API int dhdGetAngularVelocityDeg(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetAngularVelocityRad(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetAvailableCount(void);
DHD_API int dhdGetBaseAngleXDeg(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetBaseAngleXRad(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetBaseAngleZDeg(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetBaseAngleZRad(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetButton(int index, char ID DHD_DEFAULT(-1));
DHD_API unsigned int dhdGetButtonMask(char ID DHD_DEFAULT(-1));
DHD_API double dhdGetComFreq(char ID DHD_DEFAULT(-1));
DHD_API int dhdGetComMode(char ID DHD_DEFAULT(-1));
DHD_API int dhdGetComponentVersionStr(uint32_t a0, char * a1, size_t a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetDeltaEncoders(int * a0, int * a1, int * a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetDeltaJacobian(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetDeltaJointAngles(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetDeviceAngleDeg(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetDeviceAngleRad(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetDeviceCount(void);
DHD_API int dhdGetDeviceID(void);
DHD_API int dhdGetEffectorMass(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetEnc(int enc[DHD_MAX_DOF], unsigned char mask DHD_DEFAULT(0xff), char ID DHD_DEFAULT(-1));
DHD_API int dhdGetEncRange(int * a0, int * a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetEncVelocities(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetEncoder(int a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetForce(double *fx, double *fy, double *fz, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetForceAndTorque(double * a0, double * a1, double * a2, double * a3, double * a4, double * a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetForceAndTorqueAndGripperForce(double * a0, double * a1, double * a2, double * a3, double * a4, double * a5, double * a6, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetGripperAngleDeg(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetGripperAngleRad(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetGripperAngularVelocityDeg(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetGripperAngularVelocityRad(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetGripperEncoder(int * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetGripperFingerPos(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetGripperGap(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetGripperLinearVelocity(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetGripperThumbPos(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetJointAngleRange(double * a0, double * a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetJointAngles(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetJointVelocities(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetLinearVelocity(double *vx, double *vy, double *vz, char ID DHD_DEFAULT(-1));
DHD_API double dhdGetMaxForce(char ID DHD_DEFAULT(-1));
DHD_API double dhdGetMaxGripperForce(char ID DHD_DEFAULT(-1));
DHD_API double dhdGetMaxTorque(char ID DHD_DEFAULT(-1));
DHD_API int dhdGetOrientationDeg(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetOrientationFrame(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetOrientationRad(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetPosition(double *px, double *py, double *pz, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetPositionAndOrientationDeg(double * a0, double * a1, double * a2, double * a3, double * a4, double * a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetPositionAndOrientationFrame(double * a0, double * a1, double * a2, double * a3, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetPositionAndOrientationRad(double * a0, double * a1, double * a2, double * a3, double * a4, double * a5, char ID DHD_DEFAULT(-1));
DHD_API void dhdGetSDKVersion(int *major, int *minor, int *release, int *revision);
DHD_API const char *dhdGetSDKVersionStr(void);
DHD_API int dhdGetSerialNumber(unsigned short *sn, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetStatus(int status[DHD_MAX_STATUS], char ID DHD_DEFAULT(-1));
DHD_API const char * dhdGetSystemName(char ID DHD_DEFAULT(-1));
DHD_API int dhdGetSystemRev(char ID DHD_DEFAULT(-1));
DHD_API int dhdGetSystemType(char ID DHD_DEFAULT(-1));
DHD_API double dhdGetTime(void);
DHD_API int dhdGetVelocityThreshold(unsigned int *val, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetVersion(double *ver, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetWatchdog(unsigned char * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetWristEncoders(int * a0, int * a1, int * a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetWristJacobian(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdGetWristJointAngles(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdGripperAngleRadToEncoder(double a0, int * a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdGripperEncoderToAngleRad(int a0, double * a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdGripperEncoderToGap(int a0, double * a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdGripperForceToMotor(double a0, unsigned short * a1, int * a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdGripperGapToEncoder(double a0, int * a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdGripperMotorToForce(unsigned short a0, double * a1, int * a2, char ID DHD_DEFAULT(-1));
DHD_API bool dhdHasActiveGripper(char ID DHD_DEFAULT(-1));
DHD_API bool dhdHasActiveWrist(char ID DHD_DEFAULT(-1));
DHD_API bool dhdHasBase(char ID DHD_DEFAULT(-1));
DHD_API bool dhdHasGripper(char ID DHD_DEFAULT(-1));
DHD_API bool dhdHasWrist(char ID DHD_DEFAULT(-1));
DHD_API bool dhdIsLeftHanded(char ID DHD_DEFAULT(-1));
DHD_API int dhdJointAnglesToGravityJointTorques(double * a0, double * a1, unsigned char a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdJointAnglesToInertiaMatrix(double * a0, double * a1, char ID DHD_DEFAULT(-1));
DHD_API char dhdKbGet(void);
DHD_API bool dhdKbHit(void);
DHD_API int dhdOpen(void);
DHD_API int dhdOpenID(char ID);
DHD_API int dhdOpenSerial(int serial);
DHD_API int dhdOpenType(int type);
DHD_API int dhdPreloadMot(unsigned short * a0, unsigned char a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdPreset(int * a0, unsigned char a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdReadConfigFromFile(char * a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdReset(char ID DHD_DEFAULT(-1));
DHD_API int dhdSetBaseAngleXDeg(double a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetBaseAngleXRad(double a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetBaseAngleZDeg(double a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetBaseAngleZRad(double a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetBrakes(int val DHD_DEFAULT(DHD_ON), char ID DHD_DEFAULT(-1));
DHD_API int dhdSetBrk(unsigned char a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetComMode(int a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetDeltaJointTorques(double a0, double a1, double a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetDeltaMotor(unsigned short a0, unsigned short a1, unsigned short a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetDevice(char ID DHD_DEFAULT(-1));
DHD_API int dhdSetDeviceAngleDeg(double a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetDeviceAngleRad(double a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetEffectorMass(double a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetForce(double fx, double fy, double fz, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetForceAndGripperForce(double a0, double a1, double a2, double a3, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetForceAndTorque(double fx, double fy, double fz, double tx, double ty, double tz, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetForceAndTorqueAndGripperForce(double fx, double fy, double fz, double tx, double ty, double tz, double fg, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetForceAndWristJointTorques(double a0, double a1, double a2, double a3, double a4, double a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetForceAndWristJointTorquesAndGripperForce(double a0, double a1, double a2, double a3, double a4, double a5, double a6, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetGravityCompensation(int val DHD_DEFAULT(DHD_ON), char ID DHD_DEFAULT(-1));
DHD_API int dhdSetGripperMotor(unsigned short a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetJointTorques(double * a0, unsigned char a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetMaxForce(double f, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetMaxGripperForce(double a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetMaxTorque(double a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetMot(unsigned short * a0, unsigned char a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetMotor(int a0, unsigned short a1, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetOutput(unsigned int a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetStandardGravity(double a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetTimeGuard(int a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetVelocityThreshold(unsigned int val, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetVibration(double a0, double a1, int a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetWatchdog(unsigned char a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetWristJointTorques(double a0, double a1, double a2, char ID DHD_DEFAULT(-1));
DHD_API int dhdSetWristMotor(unsigned short a0, unsigned short a1, unsigned short a2, char ID DHD_DEFAULT(-1));
DHD_API void dhdSleep(double sec);
DHD_API int dhdStop(char ID DHD_DEFAULT(-1));
DHD_API int dhdUpdateEncoders(char ID DHD_DEFAULT(-1));
DHD_API int dhdWaitForReset(int a0, char ID DHD_DEFAULT(-1));
DHD_API int dhdWristEncoderToOrientation(int a0, int a1, int a2, double * a3, double * a4, double * a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdWristEncodersToJointAngles(int a0, int a1, int a2, double * a3, double * a4, double * a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdWristGravityJointTorques(double a0, double a1, double a2, double * a3, double * a4, double * a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdWristJointAnglesToEncoders(double a0, double a1, double a2, int * a3, int * a4, int * a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdWristJointAnglesToJacobian(double a0, double a1, double a2, double * a3, char ID DHD_DEFAULT(-1));
DHD_API int dhdWristJointTorquesExtrema(double a0, double a1, double a2, double * a3, double * a4, char ID DHD_DEFAULT(-1));
DHD_API int dhdWristMotorToTorque(unsigned short a0, unsigned short a1, unsigned short a2, int a3, int a4, int a5, double * a6, double * a7, double * a8, char ID DHD_DEFAULT(-1));
DHD_API int dhdWristOrientationToEncoder(double a0, double a1, double a2, int * a3, int * a4, int * a5, char ID DHD_DEFAULT(-1));
DHD_API int dhdWristTorqueToMotor(double a0, double a1, double a2, int a3, int a4, int a5, unsigned short * a6, unsigned short * a7, unsigned short * a8, char ID DHD_DEFAULT(-1));
DHD_API int drdAutoInit(char ID DHD_DEFAULT(-1));
DHD_API int drdCheckInit(char ID DHD_DEFAULT(-1));
DHD_API int drdClose(char ID DHD_DEFAULT(-1));
DHD_API int drdEnableFilter(bool a0, char ID DHD_DEFAULT(-1));
DHD_API double drdGetCtrlFreq(char ID DHD_DEFAULT(-1));
DHD_API int drdGetDeviceID(void);
DHD_API double drdGetEncDGain(char ID DHD_DEFAULT(-1));
DHD_API double drdGetEncIGain(char ID DHD_DEFAULT(-1));
DHD_API int drdGetEncMoveParam(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API double drdGetEncPGain(char ID DHD_DEFAULT(-1));
DHD_API int drdGetEncTrackParam(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int drdGetGripMoveParam(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int drdGetGripTrackParam(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API double drdGetMotRatioMax(char ID DHD_DEFAULT(-1));
DHD_API int drdGetPosMoveParam(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int drdGetPosTrackParam(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int drdGetPositionAndOrientation(double * a0, double * a1, double * a2, double * a3, double * a4, double * a5, double * a6, double * a7, char ID DHD_DEFAULT(-1));
DHD_API int drdGetPriorities(int * a0, int * a1, char ID DHD_DEFAULT(-1));
DHD_API int drdGetRotMoveParam(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int drdGetRotTrackParam(double * a0, double * a1, double * a2, char ID DHD_DEFAULT(-1));
DHD_API int drdGetVelocity(double * a0, double * a1, double * a2, double * a3, double * a4, double * a5, double * a6, char ID DHD_DEFAULT(-1));
DHD_API int drdHold(char ID DHD_DEFAULT(-1));
DHD_API bool drdIsFiltering(char ID DHD_DEFAULT(-1));
DHD_API bool drdIsInitialized(char ID DHD_DEFAULT(-1));
DHD_API bool drdIsMoving(char ID DHD_DEFAULT(-1));
DHD_API bool drdIsRunning(char ID DHD_DEFAULT(-1));
DHD_API bool drdIsSupported(char ID DHD_DEFAULT(-1));
DHD_API int drdLock(bool a0, bool a1, char ID DHD_DEFAULT(-1));
DHD_API int drdMoveTo(double * a0, bool a1, char ID DHD_DEFAULT(-1));
DHD_API int drdMoveToAllEnc(int * a0, bool a1, char ID DHD_DEFAULT(-1));
DHD_API int drdMoveToEnc(int a0, int a1, int a2, bool a3, char ID DHD_DEFAULT(-1));
DHD_API int drdMoveToGrip(double a0, bool a1, char ID DHD_DEFAULT(-1));
DHD_API int drdMoveToPos(double x, double y, double z, bool block DHD_DEFAULT(true), char ID DHD_DEFAULT(-1));
DHD_API int drdMoveToRot(double a0, double a1, double a2, bool a3, char ID DHD_DEFAULT(-1));
DHD_API int drdOpen(void);
DHD_API int drdOpenID(char ID);
DHD_API int drdPrecisionInit(char ID DHD_DEFAULT(-1));
DHD_API int drdRegulateGrip(bool a0, char ID DHD_DEFAULT(-1));
DHD_API int drdRegulatePos(bool a0, char ID DHD_DEFAULT(-1));
DHD_API int drdRegulateRot(bool a0, char ID DHD_DEFAULT(-1));
DHD_API int drdSetDevice(char ID DHD_DEFAULT(-1));
DHD_API int drdSetEncDGain(double a0, char ID DHD_DEFAULT(-1));
DHD_API int drdSetEncIGain(double a0, char ID DHD_DEFAULT(-1));
DHD_API int drdSetEncMoveParam(double a0, double a1, double a2, char ID DHD_DEFAULT(-1));
DHD_API int drdSetEncPGain(double a0, char ID DHD_DEFAULT(-1));
DHD_API int drdSetEncTrackParam(double a0, double a1, double a2, char ID DHD_DEFAULT(-1));
DHD_API int drdSetForceAndTorqueAndGripperForce(double a0, double a1, double a2, double a3, double a4, double a5, double a6, char ID DHD_DEFAULT(-1));
DHD_API int drdSetForceAndWristJointTorquesAndGripperForce(double a0, double a1, double a2, double a3, double a4, double a5, double a6, char ID DHD_DEFAULT(-1));
DHD_API int drdSetGripMoveParam(double a0, double a1, double a2, char ID DHD_DEFAULT(-1));
DHD_API int drdSetGripTrackParam(double a0, double a1, double a2, char ID DHD_DEFAULT(-1));
DHD_API int drdSetMotRatioMax(double a0, char ID DHD_DEFAULT(-1));
DHD_API int drdSetPosMoveParam(double a0, double a1, double a2, char ID DHD_DEFAULT(-1));
DHD_API int drdSetPosTrackParam(double a0, double a1, double a2, char ID DHD_DEFAULT(-1));
DHD_API int drdSetPriorities(int a0, int a1, char ID DHD_DEFAULT(-1));
DHD_API int drdSetRotMoveParam(double a0, double a1, double a2, char ID DHD_DEFAULT(-1));
DHD_API int drdSetRotTrackParam(double a0, double a1, double a2, char ID DHD_DEFAULT(-1));
DHD_API int drdStart(char ID DHD_DEFAULT(-1));
DHD_API int drdStop(bool frc DHD_DEFAULT(false), char ID DHD_DEFAULT(-1));
DHD_API int drdTrack(double * a0, char ID DHD_DEFAULT(-1));
DHD_API int drdTrackAllEnc(int * a0, char ID DHD_DEFAULT(-1));
DHD_API int drdTrackEnc(int a0, int a1, int a2, char ID DHD_DEFAULT(-1));
DHD_API int drdTrackGrip(double a0, char ID DHD_DEFAULT(-1));
DHD_API int drdTrackPos(double a0, double a1, double a2, char ID DHD_DEFAULT(-1));
DHD_API int drdTrackRot(double a0, double a1, double a2, char ID DHD_DEFAULT(-1));
DHD_API void drdWaitForTick(char ID DHD_DEFAULT(-1));

#endif /* DELTA_HAPTICS_DHDC_H */
