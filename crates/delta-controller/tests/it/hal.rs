use core::convert::Infallible;

use delta_controller::hal::{ForceSensor, MotorDrive, PwmDirMotor, QuadratureEncoder};
use delta_controller::{App, Config, Device, HomingMode};
use delta_proto::{Command, StateId};
use embedded_hal::digital::{ErrorType as PinErrorType, OutputPin};
use embedded_hal::pwm::{ErrorType as PwmErrorType, SetDutyCycle};

#[derive(Debug, Default)]
struct FakePwm {
    duty: u16,
    writes: Vec<u16>,
}
impl PwmErrorType for FakePwm {
    type Error = Infallible;
}
impl SetDutyCycle for FakePwm {
    fn max_duty_cycle(&self) -> u16 {
        1000
    }
    fn set_duty_cycle(&mut self, duty: u16) -> Result<(), Infallible> {
        self.duty = duty;
        self.writes.push(duty);
        Ok(())
    }
}

#[derive(Debug, Default)]
struct FakePin {
    high: bool,
}
impl PinErrorType for FakePin {
    type Error = Infallible;
}
impl OutputPin for FakePin {
    fn set_low(&mut self) -> Result<(), Infallible> {
        self.high = false;
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        self.high = true;
        Ok(())
    }
}

#[test]
fn pwm_dir_motor_maps_sign_to_pin_and_magnitude_to_duty() {
    let mut m = PwmDirMotor::new(FakePwm::default(), FakePin::default(), false, 10_000);
    m.set_output(5000).unwrap();
    m.set_output(2500).unwrap();
    m.set_output(-10000).unwrap();
    m.set_output(i16::MIN).unwrap(); // clamped to 100 %
    let (pwm, pin) = m.release();
    // 0 before the first direction set, 500, 250, 0 before reversing, 1000, 1000.
    assert_eq!(pwm.writes, vec![0, 500, 250, 0, 1000, 1000]);
    assert!(!pin.high);
    let mut m = PwmDirMotor::new(FakePwm::default(), FakePin::default(), true, 10_000);
    m.set_output(100).unwrap();
    let (pwm, pin) = m.release();
    assert!(!pin.high, "inverted");
    assert_eq!(pwm.duty, 10);
}

struct FixedEncoder(i32);
impl QuadratureEncoder for FixedEncoder {
    fn count(&mut self) -> i32 {
        self.0
    }
}
struct ZeroForce;
impl ForceSensor for ZeroForce {
    fn sample(&mut self) -> [i16; 3] {
        [0; 3]
    }
}
#[derive(Default)]
struct RecordingMotor {
    last: i16,
    fail: bool,
}
impl MotorDrive for RecordingMotor {
    type Error = ();
    fn set_output(&mut self, duty: i16) -> Result<(), ()> {
        self.last = duty;
        if self.fail {
            Err(())
        } else {
            Ok(())
        }
    }
}

fn homed_app() -> App {
    let mut c = Config::default();
    c.require_heartbeat = false;
    let q = delta_core::kinematics::inverse_kinematics(
        &c.model.geometry,
        &delta_core::nalgebra::Vector3::new(0.0, 0.0, 0.091),
    )
    .unwrap();
    c.homing.mode = HomingMode::AssumeAtPower { theta_rad: q.into() };
    c.homing.home_on_boot = true;
    App::new(c).unwrap()
}

#[test]
fn device_reads_sensors_ticks_and_writes_motors() {
    let enc = [FixedEncoder(5), FixedEncoder(6), FixedEncoder(7)];
    let motors = [
        RecordingMotor::default(),
        RecordingMotor::default(),
        RecordingMotor::default(),
    ];
    let mut dev = Device::new(homed_app(), enc, motors, ZeroForce);
    assert_eq!(dev.poll_tick(0).telemetry.state, StateId::Idle);
    dev.handle(&Command::Enable).unwrap();
    let mut out = dev.poll_tick(1000);
    for k in 2..10 {
        out = dev.poll_tick(k * 1000);
    }
    assert_eq!(out.telemetry.state, StateId::Active);
    assert!(out.actuation.duty.iter().all(|&d| d != 0));
    dev.handle(&Command::EmergencyStop).unwrap();
    let (_, _, motors, _) = dev.release();
    assert!(
        motors.iter().all(|m| m.last == 0),
        "estop zeroes the motors at once"
    );
}

#[test]
fn motor_errors_fault_the_device() {
    let enc = [FixedEncoder(0), FixedEncoder(0), FixedEncoder(0)];
    let motors = [
        RecordingMotor::default(),
        RecordingMotor { last: 0, fail: true },
        RecordingMotor::default(),
    ];
    let mut dev = Device::new(homed_app(), enc, motors, ZeroForce);
    dev.poll_tick(0);
    assert_eq!(
        dev.app().state(),
        delta_controller::State::Fault(delta_controller::FaultKind::Actuator { motor: 1 })
    );
    assert!(dev.actuator_errors() >= 1);
}
