//! The plant in the loop: `delta-sim`'s plant wired to the virtual board's
//! pins, stepped in lockstep with the board's core cycles.
//!
//! **Coupling (per control period of 1 ms = 168 000 core cycles: the plant
//! loop runs 1 kHz images; `--lockstep` takes the period from the image's
//! TIM7, `crate::lockstep`).** The
//! board's TIM7 tick reads TIM2/3/8 and the force scans and writes TIM1's
//! compare registers within its first ~25 µs. At the middle of each period
//! the loop reads the outputs (compare, direction pins, MOE, driver enable),
//! steps the plant one period with that drive, and presents its sensors:
//! the encoder counts on TIM2/3/8, the force counts as ADC codes around
//! mid-scale. So tick k sees the plant after k steps and drives step k, as
//! the in-process run does.
//!
//! **Drive.** The signed duty is `±round(CCR × duty_full_scale / ARR)`,
//! positive when the leg's DIR pin is high (the wiring of the firmware's
//! `pins::MOTOR_INVERTED`, all straight); zero when the channel is forced
//! inactive or MOE is off; braking while the drivers are enabled with zero
//! duty. The firmware's `split_duty` rounds the duty to ARR steps (4200),
//! so the plant's duty can differ from the controller's by one count in
//! ±`duty_full_scale`.

use delta_core::nalgebra::Vector3;
use delta_proto::{
    encode_host, Actuation, Command, DeviceDecoder, DeviceMsg, DeviceSpec, HostMsg, ProtoError, StateId,
    Strategy, Telemetry, MAX_FRAME, PROTOCOL_VERSION,
};
use delta_sim::{NoUser, PlantSim, SimConfig, User};

use crate::periph::{Outputs, CORE_HZ};
use crate::{Board, Stop};

/// What stops the loop.
#[derive(Debug)]
pub enum PlantLoopError {
    /// The core locked up.
    Board(Stop),
    /// The plant simulation failed.
    Plant(delta_sim::SimError),
    /// The board sent a frame that does not decode.
    Frame(ProtoError),
    /// The board did not reach the state a script waits for.
    Timeout(&'static str),
    /// The image ticks at this rate, Hz, not the plant loop's 1 kHz.
    Rate(u64),
}

impl std::fmt::Display for PlantLoopError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlantLoopError::Board(s) => write!(f, "the virtual board stopped: {s:?}"),
            PlantLoopError::Plant(e) => write!(f, "the plant failed: {e}"),
            PlantLoopError::Frame(e) => write!(f, "the board sent an undecodable frame: {e}"),
            PlantLoopError::Timeout(what) => write!(f, "the board did not {what}"),
            PlantLoopError::Rate(hz) => write!(
                f,
                "the image ticks at {hz} Hz and this plant loop steps at 1 kHz: run it with \
                 --lockstep (`host-sim run --link vboard --rate-hz {hz}`)"
            ),
        }
    }
}

impl std::error::Error for PlantLoopError {}

/// Cycles per control period at a 1 kHz tick: the plant loop's period (its
/// plant steps at 1 kHz), and the step of a lockstep boot until the image
/// has started its tick.
pub const PERIOD_CYCLES: u64 = CORE_HZ / 1000;

/// The board and its plant.
#[derive(Debug)]
pub struct PlantLoop {
    /// The virtual board.
    pub board: Board,
    /// The plant.
    pub plant: PlantSim,
    spec: DeviceSpec<f64>,
    /// Control periods stepped.
    pub periods: u64,
    /// The drive of the last period.
    pub last_drive: Actuation,
    decoder: DeviceDecoder<MAX_FRAME>,
    seq: u32,
}

/// What the board sent during [`PlantLoop::exchange`].
#[derive(Debug, Clone, Default)]
pub struct Exchange {
    /// Messages other than telemetry and state.
    pub msgs: Vec<DeviceMsg>,
    /// The state of each telemetry record (the UART streams every 20th
    /// tick).
    pub states: Vec<StateId>,
    /// Instructions of the control tick (TIM7's handler) of each period.
    pub tick_instructions: Vec<u64>,
    /// The last telemetry record.
    pub last: Option<Telemetry>,
}

/// The plant at power-up: the default device at 1 kHz, at rest with every
/// arm on its upper stop (as `host-sim`'s runs start).
pub fn power_up_plant() -> Result<PlantSim, PlantLoopError> {
    let config = SimConfig {
        control_rate_hz: 1000.0,
        ..SimConfig::default()
    };
    let stop = config.spec.upper_stop_rad;
    PlantSim::at_angles(config, &Vector3::repeat(stop)).map_err(PlantLoopError::Plant)
}

/// The signed drive the plant sees from the board's outputs.
pub fn drive(out: &Outputs, duty_full_scale: i16) -> Actuation {
    let top = u32::from(out.top.max(1));
    let full = duty_full_scale.max(1) as u32;
    let duty = [0, 1, 2].map(|i| {
        let mag = ((u32::from(out.compare[i]) * full + top / 2) / top).min(full) as i16;
        if out.dir_high[i] {
            mag
        } else {
            -mag
        }
    });
    if !out.drivers_enabled {
        return Actuation::OFF;
    }
    Actuation {
        duty,
        brake: duty == [0; 3],
    }
}

impl PlantLoop {
    /// The board at power-on and the plant at rest on its upper stops (as
    /// `host-sim`'s runs start).
    pub fn new(board: Board) -> Result<Self, PlantLoopError> {
        let plant = power_up_plant()?;
        let spec = plant.config().spec;
        let mut me = Self {
            board,
            plant,
            spec,
            periods: 0,
            last_drive: Actuation::OFF,
            decoder: DeviceDecoder::new(),
            seq: 0,
        };
        me.present();
        Ok(me)
    }

    fn present(&mut self) {
        let s = self.plant.sensors();
        let inputs = &mut self.board.periph().inputs;
        inputs.encoder_counts = s.encoder_counts;
        inputs.force_adc = s
            .force_counts
            .map(|c| (2048 + i32::from(c)).clamp(0, 4095) as u16);
    }

    /// Runs `periods` control periods with `user` on the handle.
    pub fn run<U: User + ?Sized>(&mut self, periods: u64, user: &mut U) -> Result<(), PlantLoopError> {
        for _ in 0..periods {
            match self.board.periph().tick_period_cycles() {
                Some(p) if p != PERIOD_CYCLES => return Err(PlantLoopError::Rate(CORE_HZ / p)),
                _ => {}
            }
            let mid = (self.board.cycles() / PERIOD_CYCLES) * PERIOD_CYCLES + PERIOD_CYCLES / 2;
            let mid = if mid <= self.board.cycles() {
                mid + PERIOD_CYCLES
            } else {
                mid
            };
            self.board.run_until(mid).map_err(PlantLoopError::Board)?;
            let out = self.board.periph().outputs();
            self.last_drive = drive(&out, self.spec.duty_full_scale);
            self.plant
                .step(&self.last_drive, user)
                .map_err(PlantLoopError::Plant)?;
            self.present();
            self.periods += 1;
        }
        Ok(())
    }

    /// [`PlantLoop::run`] with nobody on the handle.
    pub fn run_free(&mut self, periods: u64) -> Result<(), PlantLoopError> {
        self.run(periods, &mut NoUser)
    }

    /// Sends a frame to the board's USART2.
    pub fn send(&mut self, msg: &HostMsg) {
        let mut buf = [0u8; MAX_FRAME];
        // Every HostMsg fits in MAX_FRAME (delta-proto's size tests).
        if let Ok(frame) = encode_host(msg, &mut buf) {
            self.board.send(frame);
        }
    }

    /// Sends `command` with the next sequence number.
    pub fn command(&mut self, command: Command) {
        self.seq = self.seq.wrapping_add(1);
        let seq = self.seq;
        self.send(&HostMsg::Command { seq, command });
    }

    /// Runs `periods` with nobody on the handle and a heartbeat every 20
    /// periods (the controller's link watchdog while Active), and collects
    /// what the board sent.
    pub fn exchange(&mut self, periods: u64) -> Result<Exchange, PlantLoopError> {
        let mut ex = Exchange::default();
        for k in 0..periods {
            if k % 20 == 0 {
                self.send(&HostMsg::Heartbeat);
            }
            let (before, _) = self.board.tick_instructions();
            self.run_free(1)?;
            ex.tick_instructions
                .push(self.board.tick_instructions().0 - before);
            for &b in &self.board.take_sent() {
                match self.decoder.feed(b) {
                    None => {}
                    Some(Err(e)) => return Err(PlantLoopError::Frame(e)),
                    Some(Ok(DeviceMsg::Telemetry(t))) => {
                        ex.states.push(t.state);
                        ex.last = Some(t);
                    }
                    Some(Ok(DeviceMsg::State(_))) => {}
                    Some(Ok(m)) => ex.msgs.push(m),
                }
            }
        }
        Ok(ex)
    }

    /// Boots (300 ms), says Hello and homes: returns once the first Idle
    /// record arrives (within 3 s), with what came meanwhile. The handle,
    /// unheld and braked in Idle, sinks out of the workspace an Enable
    /// accepts within ~100 ticks (in-process alike): enable right after.
    pub fn boot_and_home(&mut self) -> Result<Exchange, PlantLoopError> {
        self.run_free(300)?;
        self.send(&HostMsg::Hello {
            protocol_version: PROTOCOL_VERSION,
            host_seq: 0,
        });
        self.seq = 0;
        self.command(Command::Home);
        let mut all = Exchange::default();
        for _ in 0..150 {
            let ex = self.exchange(20)?;
            all.msgs.extend(ex.msgs);
            all.tick_instructions.extend(ex.tick_instructions);
            let idle = ex.states.last() == Some(&StateId::Idle);
            all.last = ex.last;
            all.states.extend(ex.states);
            if idle {
                return Ok(all);
            }
        }
        Err(PlantLoopError::Timeout("reach Idle within 3 s of Home"))
    }

    /// Selects and enables `strategy` and runs it `periods` periods.
    pub fn run_strategy(&mut self, strategy: Strategy, periods: u64) -> Result<Exchange, PlantLoopError> {
        self.command(Command::SelectStrategy(strategy));
        self.command(Command::Enable);
        self.exchange(periods)
    }
}
