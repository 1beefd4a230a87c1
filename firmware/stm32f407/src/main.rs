//! delta-haptics firmware for an STM32F407 board (STM32F4-Discovery class).
//!
//! Thin board code: the pins ([`pins`]), the peripherals as the controller's
//! hardware traits ([`pwm`], [`encoders`], [`force_adc`]), the link
//! ([`serial`], [`link`]), the safety net ([`safe_state`], [`watchdog`],
//! [`clocks`]) and the RTIC v2 task set below. All control logic is
//! `delta_controller::Device`; the board's own logic is in the host-tested
//! crate `delta_board_logic` (`logic/`).
//!
//! # Tasks and priorities (NVIC: 4 bits, RTIC priorities 1 = lowest)
//!
//! | task        | kind                           | prio | does                                                      |
//! |-------------|--------------------------------|------|-----------------------------------------------------------|
//! | `usart2`, `rx_dma` | hardware: USART2 idle line / errors, DMA1 stream 5 half/full | 5 | drain the RX ring into the frame decoder; each frame classified (`delta_board_logic::frame`): a valid one restarts the link watchdog, `EmergencyStop` is flagged for the tick at once, the rest → `commands` |
//! | `tx_dma`    | hardware: DMA1 stream 6 complete | 5  | next chunk of the TX queue to the DMA                    |
//! | `stall_check` | hardware: SysTick, 1 kHz     | 6    | the tick's stall monitor (`delta_board_logic::stall`): no completed tick over two checks, outputs off (duty 0, MOE off, drivers disabled) until the IWDG resets |
//! | `tick`      | hardware: TIM7 update, 1 kHz   | 4    | force ADC health, board fault conditions, the local Home button, `Device::poll_tick`, output gate, telemetry hand-off, overrun flag, watchdog feed |
//! | `usb_fs`    | hardware: OTG_FS               | 3    | USB CDC-ACM: `usb-device` poll, received packets into the USB frame decoder (same path as the UART's), the next 64-byte packet out |
//! | TIM5 (HAL)  | monotonic interrupt            | 2    | keeps the 64-bit µs clock (`Mono`, TIM5 at 1 MHz)          |
//! | `telemetry` | software (async)               | 2    | frames `DeviceMsg`s (postcard + CRC + COBS) into the host port's transmit queue (UART or USB) |
//! | `commands`  | software (async)               | 1    | the protocol dispatch, `delta_controller::session::Dispatcher` (as the QEMU board's `Session`): replies, and plan / prepare / commit of each command, acknowledged by sequence number |
//! | `status`    | software (async)               | 1    | blinks the green LED, logs a status line each second       |
//!
//! **Nothing starves the link.** Bytes arrive by DMA whatever the CPU does;
//! the drain runs above the tick and shares nothing with it but two atomic
//! flags (heartbeat, emergency stop) and the command channel's short
//! critical sections, so neither the tick nor the `device` lock can delay
//! it. An emergency stop reaches the controller at the next tick (≤ 1 ms)
//! even while `commands` is busy preparing a control law.
//!
//! **Two links, one host port.** USART2 and USB CDC-ACM each decode their
//! own frames into the same command path; replies and telemetry go to the
//! interface the last `Hello` arrived on (`delta_board_logic::interface`), telemetry
//! every tick on USB and every 20th on the UART. The USB interrupt runs
//! below the tick and never takes the `device` lock (`usb.rs`).
//!
//! **Commands hold the tick's lock only for copies.** `commands` takes the
//! `device` lock (which raises it to the tick's priority) twice per
//! command: once to copy the app's [`delta_controller::Planner`], once to
//! commit the prepared result (the dispatcher's `Controls`, implemented by
//! `Locked` below). The expensive part (building a control law) runs in
//! [`delta_controller::Planner::prepare`] between the two, at the task's
//! own priority.
//!
//! # Safety design
//! See the README's "Safety" section: outputs off on panic / HardFault /
//! NMI / unexpected interrupt then reset ([`safe_state`]); IWDG fed at the
//! end of every tick ([`watchdog`]); a tick that hangs has the outputs
//! taken off by the SysTick stall monitor within three periods, and is
//! then reset by the IWDG (the tick no longer feeds it); TIM1 break input from the driver fault
//! line and the E-stop loop ([`pwm`]); debugger halt freezes TIM1 and the
//! IWDG; bounded HSE start with the clock security system ([`clocks`]);
//! homing only on an explicit `Command::Home`: from the host, or from the
//! user button held for [`HOME_BUTTON_HOLD_TICKS`] (a local `Home`, handed
//! to `commands` and prepared/committed like the host's). Board-detected faults (the break input, a
//! stalled force ADC) are reported to the controller every tick while they
//! last (`App::report_condition`), tick overruns from TIM7's pending flag
//! (`App::count_overrun`).
//!
//! # `unsafe`
//! Denied crate-wide. Allowed only in [`safe_state`] (fault handlers and the
//! crash record), [`dma`] (stream addresses, flag registers), [`pwm`]
//! (the legs' compare registers) and [`force_adc`] (sequence registers, the
//! factory calibration), each block with its reason.
#![no_std]
#![no_main]
#![deny(unsafe_code)]
#![warn(missing_docs)]

use defmt_rtt as _;

pub mod clocks;
pub mod dma;
pub mod encoders;
pub mod force_adc;
pub mod link;
pub mod pins;
pub mod pwm;
pub mod safe_state;
pub mod serial;
pub mod tick_timer;
pub mod usb;
pub mod watchdog;

use stm32f4xx_hal::pac;

/// The 1 MHz monotonic clock on TIM5 (32-bit counter, 64-bit extended).
pub type Mono = stm32f4xx_hal::timer::MonoTimerUs<pac::TIM5>;

/// Ticks the user button B1 must be held to send a local `Command::Home`
/// (0.5 s: a deliberate press, not a bump). The controller waits in Boot
/// until a `Home` arrives (`config.homing.home_on_boot` is false): from
/// the host, or from this button. Both take the same path (`commands`:
/// planner copy, prepare, commit), so a local Home is refused where the
/// host's would be (Active, Fault); it is logged, not acknowledged (it has
/// no sequence number).
pub const HOME_BUTTON_HOLD_TICKS: u32 = HOME_BUTTON_HOLD_MS * link::TICK_RATE_HZ / 1000;
/// [`HOME_BUTTON_HOLD_TICKS`] in ms.
pub const HOME_BUTTON_HOLD_MS: u32 = 500;

/// Ticks without a new force scan before the force ADC counts as stalled
/// (two scans buffers complete per tick when it runs).
pub const FORCE_STALE_TICKS: u32 = 3;

/// Buffers (ticks) averaged by the boot tare of the force sensor: 64 ms.
pub const TARE_BUFFERS: u16 = (64 * link::TICK_RATE_HZ / 1000) as u16;

#[rtic::app(device = stm32f4xx_hal::pac, peripherals = true, dispatchers = [SPI2, SPI3])]
mod app {
    use core::sync::atomic::{AtomicBool, AtomicU32, Ordering};

    use delta_board_logic::frame::classify;
    use delta_board_logic::gate::{gate, BRAKE_IN_FAULT};
    use delta_board_logic::interface::{Decimator, HostInterface, Interface};
    use delta_board_logic::monitor::{BoardConditions, Freshness, HeldButton};
    use delta_board_logic::stall::StallMonitor;
    use delta_controller::session::{Controls, Dispatched, Dispatcher, FaultEvents};
    use delta_controller::{App, CommandError, Config, Device, FaultKind, OverrunDetection, Pending};
    use delta_proto::{
        encode_device, BoardId, Command, DeviceMsg, DeviceSpec, HostDecoder, HostMsg, ProtoError, StateId,
        MAX_FRAME,
    };
    use rtic_sync::channel::{Receiver, Sender};
    use rtic_sync::make_channel;
    use rtic_time::Monotonic as _;
    use stm32f4xx_hal::prelude::*;
    use stm32f4xx_hal::rcc::{Enable, Reset};

    use super::{pac, Mono, FORCE_STALE_TICKS, HOME_BUTTON_HOLD_MS, HOME_BUTTON_HOLD_TICKS, TARE_BUFFERS};
    use crate::clocks::{self, Source};
    use crate::dma::{IntoController, Stream};
    use crate::encoders::LegEncoder;
    use crate::force_adc::{ForceAdc, LatchedForce};
    use crate::link::{self, Incoming, TICK_RATE_HZ};
    use crate::pins::{self, AliveLed, FaultLed, HomeButton, MotorEnablePin, Pins, Ports};
    use crate::pwm::{Motor, Pwm};
    use crate::serial::{self, SerialRx, SerialTx};
    use crate::tick_timer::TickTimer;
    use crate::usb::{self as usb_link, Bus, EpMemory, UsbPort, UsbTx, EP_MEMORY_WORDS, USB_CLOCK_HZ};
    use crate::watchdog::{self, Watchdog};
    use crate::{force_adc, safe_state};

    /// The device as wired on this board.
    pub type Dev = Device<LegEncoder, Motor, LatchedForce>;

    const CMD_CAPACITY: usize = 8;
    const OUT_CAPACITY: usize = 8;

    /// A `Heartbeat` arrived (set by the RX drain, taken by the tick).
    static HEARTBEAT: AtomicBool = AtomicBool::new(false);
    /// An `EmergencyStop` arrived (set by the RX drain, taken by the tick;
    /// cleared by `commands` when it commits the same command).
    static ESTOP: AtomicBool = AtomicBool::new(false);
    /// Ticks completed (the tick's last act before the feed), watched by
    /// `stall_check`.
    static TICKS_DONE: AtomicU32 = AtomicU32::new(0);
    /// The stall monitor tripped: the outputs are off, the tick neither
    /// gates them on again nor feeds the IWDG (which resets the board).
    static STALLED: AtomicBool = AtomicBool::new(false);
    /// Longest tick so far (poll_tick + hand-off), µs.
    static TICK_MAX_US: AtomicU32 = AtomicU32::new(0);
    /// Local Home presses lost because `commands` was behind.
    static HOME_DROPPED: AtomicU32 = AtomicU32::new(0);
    /// Telemetry/fault records the tick could not hand off (channel full).
    static OUT_DROPPED: AtomicU32 = AtomicU32::new(0);
    /// Serial line errors (framing, noise, overrun) and RX DMA errors.
    static RX_ERRORS: AtomicU32 = AtomicU32::new(0);
    /// Frames the decoder rejected (CRC, COBS, postcard, version).
    static FRAME_ERRORS: AtomicU32 = AtomicU32::new(0);
    /// Messages decoded.
    static FRAMES_OK: AtomicU32 = AtomicU32::new(0);
    /// Messages dropped because `commands` was behind (channel full).
    static CMD_DROPPED: AtomicU32 = AtomicU32::new(0);
    /// Force ADC restarts after an overrun or DMA error.
    static ADC_RESTARTS: AtomicU32 = AtomicU32::new(0);
    /// Bytes received over USB.
    static USB_RX_BYTES: AtomicU32 = AtomicU32::new(0);
    /// The interface replies and telemetry go to: the one the last `Hello`
    /// arrived on (`delta_board_logic::interface`).
    static HOST_PORT: HostInterface = HostInterface::new();

    /// The receive side shared by the two RX interrupts (same priority).
    #[derive(Debug)]
    pub struct RxSide {
        serial: SerialRx,
        decoder: HostDecoder<MAX_FRAME>,
        cmd_tx: Sender<'static, Incoming, CMD_CAPACITY>,
    }

    /// The USB side, owned by its interrupt: the device, its own frame
    /// decoder, the command channel.
    #[derive(Debug)]
    pub struct UsbSide {
        port: UsbPort,
        decoder: HostDecoder<MAX_FRAME>,
        cmd_tx: Sender<'static, Incoming, CMD_CAPACITY>,
    }

    /// The tick's own peripherals and monitors.
    #[derive(Debug)]
    pub struct TickParts {
        timer: TickTimer,
        pwm: Pwm,
        watchdog: Watchdog,
        motor_enable: MotorEnablePin,
        force: ForceAdc,
        home_button: HomeButton,
        home_press: HeldButton,
        /// The local Home goes to `commands` like a host command.
        home_tx: Sender<'static, Incoming, CMD_CAPACITY>,
        force_fresh: Freshness,
        /// The previous tick overran (TIM7 UIF set again when it ended):
        /// reported to the controller at the start of this one.
        overran: bool,
        out: Sender<'static, DeviceMsg, OUT_CAPACITY>,
        /// Ticks to the next telemetry record (its period follows the
        /// host port).
        decimation: Decimator,
        /// The `Fault` events sent to the host.
        fault_events: FaultEvents,
    }

    #[shared]
    struct Shared {
        device: Dev,
        tx: SerialTx,
        rx: RxSide,
        usb_tx: UsbTx,
    }

    #[local]
    struct Local {
        tick: TickParts,
        out_cmd: Sender<'static, DeviceMsg, OUT_CAPACITY>,
        out_rx: Receiver<'static, DeviceMsg, OUT_CAPACITY>,
        cmd_rx: Receiver<'static, Incoming, CMD_CAPACITY>,
        /// The protocol dispatch (`commands`).
        dispatcher: Dispatcher,
        /// `None` when the clock tree gave no exact 48 MHz from the crystal
        /// (logged).
        usb: Option<UsbSide>,
        alive_led: AliveLed,
        fault_led: FaultLed,
    }

    #[init(local = [ep_memory: EpMemory = [0; EP_MEMORY_WORDS], usb_bus: Option<Bus> = None])]
    fn init(cx: init::Context) -> (Shared, Local) {
        let dp = cx.device;
        let mut core = cx.core;

        // 1. The H-bridge inputs low before anything else (port E first).
        let e = dp.GPIOE.split();
        let pins = Pins::new(Ports {
            e,
            a: dp.GPIOA.split(),
            b: dp.GPIOB.split(),
            c: dp.GPIOC.split(),
            d: dp.GPIOD.split(),
        });

        // 2. The watchdog covers the rest of init (≈ 2 s).
        let mut watchdog = Watchdog::start(dp.IWDG);

        // 3. A debugger halt stops TIM1 (outputs off) and the IWDG
        //    (RM0090 §38.16 "Debug MCU": DBGMCU_APB1_FZ / APB2_FZ); the debug
        //    port stays readable in WFI (DBGMCU_CR).
        dp.DBGMCU.apb1_fz().modify(|_, w| w.dbg_iwdg_stop().set_bit());
        dp.DBGMCU.apb2_fz().modify(|_, w| w.dbg_tim1_stop().set_bit());
        dp.DBGMCU.cr().modify(|_, w| {
            w.dbg_sleep()
                .set_bit()
                .dbg_stop()
                .set_bit()
                .dbg_standby()
                .set_bit()
        });

        // 4. Why the previous run ended (RM0090 §7.3.21 RCC_CSR), then clear.
        let csr = dp.RCC.csr().read();
        let (watchdog_reset, software_reset, pin_reset, power_on) = (
            csr.wdgrstf().bit_is_set(),
            csr.sftrstf().bit_is_set(),
            csr.padrstf().bit_is_set(),
            csr.porrstf().bit_is_set(),
        );
        dp.RCC.csr().modify(|_, w| w.rmvf().set_bit());
        defmt::info!(
            "reset cause: watchdog {} software {} pin {} power-on {}",
            watchdog_reset,
            software_reset,
            pin_reset,
            power_on
        );
        if let Some(record) = safe_state::take_crash_record() {
            defmt::error!(
                "previous run ended in {}: words {:#010x}, file {}",
                record.kind.name(),
                record.words,
                safe_state::panic_file(&record).unwrap_or("-")
            );
        }

        // 5. Peripheral clocks (RM0090 §7.3.10-7.3.14), each reset once.
        {
            let rcc: &pac::rcc::RegisterBlock = &dp.RCC;
            pac::TIM1::enable(rcc);
            pac::TIM1::reset(rcc);
            pac::TIM8::enable(rcc);
            pac::TIM8::reset(rcc);
            pac::TIM2::enable(rcc);
            pac::TIM2::reset(rcc);
            pac::TIM3::enable(rcc);
            pac::TIM3::reset(rcc);
            pac::TIM7::enable(rcc);
            pac::TIM7::reset(rcc);
            pac::ADC1::enable(rcc);
            pac::ADC1::reset(rcc);
            pac::USART2::enable(rcc);
            pac::USART2::reset(rcc);
            pac::DMA1::enable(rcc);
            pac::DMA1::reset(rcc);
            pac::DMA2::enable(rcc);
            pac::DMA2::reset(rcc);
        }

        // 6. Clocks: bounded HSE start, CSS, PLL.
        let (clocks, source) = clocks::setup(dp.RCC);
        match source {
            Source::Hse => defmt::info!("clock: HSE 8 MHz crystal, clock security system on"),
            Source::Hsi => defmt::warn!("clock: the HSE crystal did not start in time; running from the HSI"),
        }
        if clocks.timclk2().raw() != crate::pwm::TIMER_HZ
            || clocks.timclk1().raw() != crate::tick_timer::TIMER_HZ
            || clocks.pclk1().raw() != serial::PCLK1_HZ
        {
            defmt::error!("clock tree differs from the one the timers were computed for");
        }

        let Pins {
            dir,
            mut motor_enable,
            pwm,
            unused_pwm: _,
            break_in: _,
            home_button,
            encoders: _,
            force,
            link: link_pins,
            usb: usb_pins,
            usb_power_switch: _,
            alive_led,
            fault_led,
        } = pins;

        // 7. TIM1: idle levels and break first, then the pins, MOE.
        let (pwm, _pwm_pins) = Pwm::setup(dp.TIM1, pwm);
        if !pwm.outputs_enabled() {
            defmt::warn!("TIM1 break input (PB12) is active: E-stop pressed or loop open; outputs stay off");
        }
        let spec = DeviceSpec::<f32>::default();
        let full = spec.duty_full_scale;
        let inv = pins::MOTOR_INVERTED;
        let [d0, d1, d2] = dir;
        let motors = [
            Motor::new(0, d0, inv[0], full),
            Motor::new(1, d1, inv[1], full),
            Motor::new(2, d2, inv[2], full),
        ];

        // 8. Encoders.
        let encoders = LegEncoder::setup(dp.TIM2, dp.TIM3, dp.TIM8);

        // 9. Force sensor: triggered scans by DMA (TIM1 is running), tare.
        let dma1 = dp.DMA1.controller();
        let dma2 = dp.DMA2.controller();
        let (mut force_adc, vdda) = ForceAdc::setup(dp.ADC1, dp.ADC_COMMON, Stream::new(dma2, 0), force);
        match vdda {
            Some(mv) => defmt::info!("ADC VDDA {} mV: one count = {} uV", mv, mv * 1000 / 4096),
            None => defmt::warn!("ADC VDDA measurement failed"),
        }
        let (zero, tared) = force_adc.tare(TARE_BUFFERS);
        if tared {
            defmt::info!("force sensor tared at {} counts", zero);
        } else {
            defmt::warn!(
                "force sensor tare rejected (handle loaded, amplifier off or no scans); using {}",
                zero
            );
        }

        // 10. The controller.
        // Overruns come from TIM7's pending flag, not from timestamps;
        // homing waits for a Home command (the default).
        let mut config = Config {
            tick_rate_hz: TICK_RATE_HZ as f32,
            overrun_detection: OverrunDetection::Reported,
            ..Config::default()
        };
        // Signed counts around the measured tare, 12-bit ADC: ±2048 at most.
        config.spec.force_saturation_counts = 2048;
        let app = match App::new(config) {
            Ok(app) => app,
            Err(e) => defmt::panic!("invalid controller config: {}", e),
        };
        let device = Device::new(app, encoders, motors, LatchedForce);

        // 11. now_us: TIM5 at 1 MHz.
        let _mono: Mono = dp.TIM5.monotonic_us(&mut core.NVIC, &clocks);

        // 12. Host link, both directions on DMA.
        let (serial_rx, serial_tx) =
            serial::setup(dp.USART2, link_pins, Stream::new(dma1, 5), Stream::new(dma1, 6));
        let (cmd_tx, cmd_rx) = make_channel!(Incoming, CMD_CAPACITY);
        let home_tx = cmd_tx.clone();
        let (out_tick, out_rx) = make_channel!(DeviceMsg, OUT_CAPACITY);
        let out_cmd = out_tick.clone();

        // 12b. USB CDC-ACM on OTG-FS, when the PLL's Q output is exactly
        //      48 MHz (`clocks.rs`) and comes from the crystal: the HSI's
        //      ±1 % is beyond USB full speed's ±0.25 %.
        let usb = match (source, clocks.pll48clk().map(|f| f.raw())) {
            (Source::Hse, Some(USB_CLOCK_HZ)) => Some(UsbSide {
                port: usb_link::setup(
                    stm32f4xx_hal::otg_fs::USB::new(
                        (dp.OTG_FS_GLOBAL, dp.OTG_FS_DEVICE, dp.OTG_FS_PWRCLK),
                        usb_pins,
                        &clocks,
                    ),
                    cx.local.ep_memory,
                    cx.local.usb_bus,
                ),
                decoder: HostDecoder::new(),
                cmd_tx: cmd_tx.clone(),
            }),
            (Source::Hsi, _) => {
                defmt::error!("USB off: running from the HSI (±1 %), USB needs ±0.25 %");
                None
            }
            (Source::Hse, other) => {
                defmt::error!("USB off: the 48 MHz clock is {} Hz", other.unwrap_or(0));
                None
            }
        };

        if commands::spawn().is_err() || telemetry::spawn().is_err() || status::spawn().is_err() {
            defmt::panic!("software task already spawned");
        }

        // 13. Drivers on (Idle/Boot: zero duty, braking), watchdog to its
        //     run timeout, then the tick.
        motor_enable.set_high();
        if !watchdog.configure(watchdog::RUN) {
            defmt::error!("IWDG did not accept the run timeout");
        }
        // The stall monitor's clock: SysTick every control period from
        // the core clock (PM0214 §4.5), started with the tick.
        let mut syst = core.SYST;
        syst.set_clock_source(cortex_m::peripheral::syst::SystClkSource::Core);
        syst.set_reload(clocks.hclk().raw() / TICK_RATE_HZ - 1);
        syst.clear_current();
        syst.enable_interrupt();
        syst.enable_counter();
        let timer = TickTimer::start(dp.TIM7);
        defmt::info!(
            "delta-firmware-stm32f407 {}: tick {} Hz, links: UART {} Bd (DMA, telemetry every {} ticks), USB CDC-ACM {:04x}:{:04x} {} (every {} ticks); homing on a Home command (host, or B1 held {} ms)",
            link::FIRMWARE_VERSION,
            TICK_RATE_HZ,
            pins::LINK_BAUD,
            Interface::Uart.telemetry_decimation(TICK_RATE_HZ),
            usb_link::VID,
            usb_link::PID,
            if usb.is_some() { "on" } else { "off" },
            Interface::Usb.telemetry_decimation(TICK_RATE_HZ),
            HOME_BUTTON_HOLD_MS
        );

        (
            Shared {
                device,
                tx: serial_tx,
                rx: RxSide {
                    serial: serial_rx,
                    decoder: HostDecoder::new(),
                    cmd_tx,
                },
                usb_tx: UsbTx::new(),
            },
            Local {
                tick: TickParts {
                    timer,
                    pwm,
                    watchdog,
                    motor_enable,
                    force: force_adc,
                    home_button,
                    home_press: HeldButton::new(),
                    home_tx,
                    force_fresh: Freshness::new(),
                    overran: false,
                    out: out_tick,
                    decimation: Decimator::new(),
                    fault_events: FaultEvents::default(),
                },
                out_cmd,
                out_rx,
                cmd_rx,
                dispatcher: Dispatcher::new(BoardId::Stm32f407, TICK_RATE_HZ),
                usb,
                alive_led,
                fault_led,
            },
        )
    }

    #[idle]
    fn idle(_: idle::Context) -> ! {
        loop {
            cortex_m::asm::wfi();
        }
    }

    /// The control tick (below the link, above everything else).
    #[task(binds = TIM7, priority = 4, shared = [device], local = [tick])]
    fn tick(mut cx: tick::Context) {
        let t = cx.local.tick;
        t.timer.clear_pending();
        let now_us = Mono::now().ticks();
        let heartbeat = HEARTBEAT.swap(false, Ordering::AcqRel);
        let estop = ESTOP.swap(false, Ordering::AcqRel);

        // Board inputs.
        let reading = t.force.read();
        force_adc::latch(reading.counts);
        t.force_fresh.tick(reading.fresh);
        let home_pressed = t
            .home_press
            .update(t.home_button.is_high(), HOME_BUTTON_HOLD_TICKS);
        let condition = BoardConditions {
            break_active: t.pwm.take_break(),
            force_stale: t.force_fresh.is_stale(FORCE_STALE_TICKS),
        }
        .fault();
        let overran = core::mem::take(&mut t.overran);
        if home_pressed && t.home_tx.try_send(Incoming::LocalHome).is_err() {
            HOME_DROPPED.fetch_add(1, Ordering::Relaxed);
        }

        let (telemetry, fault, haptic, ident) = cx.shared.device.lock(|d| {
            let app = d.app_mut();
            if overran {
                app.count_overrun();
            }
            if heartbeat {
                app.heartbeat();
            }
            if estop {
                app.raise_fault(FaultKind::EmergencyStop);
            }
            if let Some(f) = condition {
                app.report_condition(f.kind());
            }
            let telemetry = d.poll_tick(now_us).telemetry;
            (
                telemetry,
                d.app().fault_report(),
                d.app().streamed_state(),
                d.app().ident_sample(),
            )
        });

        // The output gate (`delta_board_logic::gate`): in Fault every
        // leg's channel is forced low at once and the drivers brake; MOE
        // comes back only outside Fault.
        // After a stall the monitor owns the outputs (off) until the reset.
        if !STALLED.load(Ordering::Acquire) {
            let g = gate(fault.is_some(), t.pwm.outputs_enabled(), BRAKE_IN_FAULT);
            t.pwm.set_running(g.pwm_running);
            if g.enable_outputs {
                t.pwm.enable_outputs();
            }
            t.motor_enable.set_state(g.drivers_enabled.into());
        }
        t.pwm.clear_update();

        // A `Fault` message when the controller enters Fault or its fault
        // changes (an emergency stop replaces any other). Logged by
        // `telemetry` (no logging in the tick: the logger's code has panic
        // paths of its own).
        if let Some((code, detail)) = t.fault_events.update(fault) {
            send_or_count(&mut t.out, DeviceMsg::Fault { code, detail });
        }
        // Identification samples go out every tick (the fit needs each).
        if let Some(sample) = ident {
            send_or_count(&mut t.out, DeviceMsg::Identification(sample));
        }
        if t.decimation
            .due(HOST_PORT.get().telemetry_decimation(TICK_RATE_HZ))
        {
            if let Some(state) = haptic {
                send_or_count(&mut t.out, DeviceMsg::State(state));
            }
            send_or_count(&mut t.out, DeviceMsg::Telemetry(telemetry));
        }
        ADC_RESTARTS.store(t.force.restarts(), Ordering::Relaxed);

        let took_us = Mono::now().ticks().saturating_sub(now_us) as u32;
        TICK_MAX_US.fetch_max(took_us, Ordering::Relaxed);
        // Overrun: the next period already started (UIF set again). The
        // controller counts it at the next tick.
        t.overran = t.timer.pending();
        if !STALLED.load(Ordering::Acquire) {
            TICKS_DONE.fetch_add(1, Ordering::Release);
            t.watchdog.feed();
        }
    }

    /// The tick's stall monitor (above everything, one check per control
    /// period): when no tick completed over two checks the outputs go off
    /// and stay off (checked again every period) until the IWDG resets.
    #[task(binds = SysTick, priority = 6, local = [monitor: StallMonitor = StallMonitor::new()])]
    fn stall_check(cx: stall_check::Context) {
        if cx.local.monitor.check(TICKS_DONE.load(Ordering::Acquire)) {
            STALLED.store(true, Ordering::Release);
            safe_state::force_outputs_off();
        }
    }

    fn send_or_count(sender: &mut Sender<'static, DeviceMsg, OUT_CAPACITY>, msg: DeviceMsg) {
        if sender.try_send(msg).is_err() {
            OUT_DROPPED.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// One decoded frame from `interface` (both links' receive paths),
    /// as `delta_board_logic::frame` classifies it: the link kept alive, the
    /// host interface taken by a `Hello`, an emergency stop flagged for the
    /// tick, the frame queued for `commands`.
    fn on_frame(
        frame: Result<HostMsg, ProtoError>,
        interface: Interface,
        cmd_tx: &mut Sender<'static, Incoming, CMD_CAPACITY>,
    ) {
        let class = classify(&frame);
        if frame.is_ok() {
            FRAMES_OK.fetch_add(1, Ordering::Relaxed);
        } else {
            FRAME_ERRORS.fetch_add(1, Ordering::Relaxed);
        }
        if class.alive {
            HEARTBEAT.store(true, Ordering::Release);
        }
        if class.hello {
            HOST_PORT.on_hello(interface);
        }
        if class.emergency_stop {
            ESTOP.store(true, Ordering::Release);
        }
        if class.queue && cmd_tx.try_send(Incoming::Frame(frame)).is_err() {
            CMD_DROPPED.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Drains the RX ring (not inlined: both RX interrupts call it) into
    /// the UART's frame decoder.
    #[inline(never)]
    fn drain_rx(rx: &mut RxSide) {
        let RxSide {
            serial,
            decoder,
            cmd_tx,
        } = rx;
        let drained = serial.drain(|byte| {
            if let Some(result) = decoder.feed(byte) {
                on_frame(result, Interface::Uart, cmd_tx);
            }
        });
        let errors = drained.line_errors + u32::from(drained.dma_error);
        if errors > 0 {
            RX_ERRORS.fetch_add(errors, Ordering::Relaxed);
        }
    }

    /// USART2: idle line (a frame ended) and line errors.
    #[task(binds = USART2, priority = 5, shared = [rx])]
    fn usart2(mut cx: usart2::Context) {
        cx.shared.rx.lock(drain_rx);
    }

    /// DMA1 stream 5 (USART2 RX): half / full ring.
    #[task(binds = DMA1_STREAM5, priority = 5, shared = [rx])]
    fn rx_dma(mut cx: rx_dma::Context) {
        cx.shared.rx.lock(drain_rx);
    }

    /// DMA1 stream 6 (USART2 TX): chunk sent, start the next.
    #[task(binds = DMA1_STREAM6, priority = 5, shared = [tx])]
    fn tx_dma(mut cx: tx_dma::Context) {
        cx.shared.tx.lock(|tx| tx.on_interrupt());
    }

    /// OTG-FS (below the tick): enumeration and control requests, received
    /// bytes into the USB frame decoder, the next bulk packet of the
    /// transmit queue. Also pended by `telemetry` when it queues a frame.
    #[task(binds = OTG_FS, priority = 3, shared = [usb_tx], local = [usb])]
    fn usb_fs(mut cx: usb_fs::Context) {
        let Some(UsbSide {
            port,
            decoder,
            cmd_tx,
        }) = cx.local.usb.as_mut()
        else {
            return;
        };
        let configured = port.service();
        let received = port.receive(|byte| {
            if let Some(result) = decoder.feed(byte) {
                on_frame(result, Interface::Usb, cmd_tx);
            }
        });
        if received > 0 {
            USB_RX_BYTES.fetch_add(received as u32, Ordering::Relaxed);
        }
        cx.shared.usb_tx.lock(|queue| port.transmit(configured, queue));
    }

    /// Frames outgoing messages into the transmit queue of the host port.
    #[task(priority = 2, shared = [tx, usb_tx], local = [out_rx, fault_led, frame: [u8; MAX_FRAME] = [0; MAX_FRAME]])]
    async fn telemetry(mut cx: telemetry::Context) {
        while let Ok(out) = cx.local.out_rx.recv().await {
            match out {
                DeviceMsg::Telemetry(t) => cx.local.fault_led.set_state((t.state == StateId::Fault).into()),
                DeviceMsg::Fault { code, detail } => {
                    cx.local.fault_led.set_high();
                    defmt::error!("fault {} (detail {})", code.name(), detail);
                }
                _ => {}
            }
            match encode_device(&out, cx.local.frame) {
                Ok(frame) => match HOST_PORT.get() {
                    Interface::Uart => cx.shared.tx.lock(|tx| tx.push_frame(frame)),
                    Interface::Usb => {
                        if cx.shared.usb_tx.lock(|queue| queue.push_frame(frame)) {
                            rtic::pend(pac::Interrupt::OTG_FS);
                        }
                    }
                },
                Err(e) => defmt::error!("cannot encode a device frame: {}", e),
            }
        }
    }

    /// The dispatcher's hold on the controller: the `device` lock, taken
    /// once to copy the planner and once to commit (never while a command
    /// is prepared).
    struct Locked<'a, M>(&'a mut M);

    impl<M: rtic::Mutex<T = Dev>> Controls for Locked<'_, M> {
        fn with_app<R>(&mut self, f: impl FnOnce(&mut App) -> R) -> R {
            self.0.lock(|d| f(d.app_mut()))
        }

        fn commit(&mut self, command: &Command, pending: Pending) -> Result<(), CommandError> {
            self.0.lock(|d| {
                let r = d.app_mut().commit(pending);
                if r.is_ok() && *command == Command::EmergencyStop {
                    d.stop_motors();
                    // Applied here: the tick need not apply it again (it
                    // would re-fault after a ClearFault that followed
                    // closely).
                    ESTOP.store(false, Ordering::Release);
                }
                r
            })
        }
    }

    /// Host messages through the protocol dispatch (`Dispatcher`, the one
    /// `Session` runs), and the local Home (low priority).
    #[task(priority = 1, shared = [device], local = [cmd_rx, out_cmd, dispatcher])]
    async fn commands(mut cx: commands::Context) {
        while let Ok(incoming) = cx.local.cmd_rx.recv().await {
            let mut controls = Locked(&mut cx.shared.device);
            let frame = match incoming {
                Incoming::LocalHome => {
                    match cx.local.dispatcher.local_command(&Command::Home, &mut controls) {
                        Ok(()) => defmt::info!("Home from the user button: applied"),
                        Err(e) => defmt::warn!("Home from the user button: refused ({})", e),
                    }
                    continue;
                }
                Incoming::Frame(frame) => frame,
            };
            match frame {
                Ok(HostMsg::Hello { .. }) => defmt::info!("Hello: host port {}", HOST_PORT.get().name()),
                Err(ProtoError::VersionMismatch { .. }) => {
                    defmt::warn!("Hello with another protocol major version")
                }
                Ok(HostMsg::Sensors { .. } | HostMsg::Exit) => {
                    defmt::debug!("processor-in-the-loop message ignored on this board")
                }
                _ => {}
            }
            let Dispatched::Reply(reply) = cx.local.dispatcher.frame(frame, &mut controls) else {
                continue;
            };
            match reply {
                DeviceMsg::Applied { command, .. } => defmt::debug!("{}: applied", command.name()),
                DeviceMsg::Refused { command, reason, .. } => {
                    defmt::warn!("{}: refused ({})", command.name(), reason)
                }
                _ => {}
            }
            let _ = cx.local.out_cmd.send(reply).await;
        }
    }

    /// Green LED heartbeat and a status line each second.
    #[task(priority = 1, shared = [device, tx, usb_tx], local = [alive_led])]
    async fn status(mut cx: status::Context) {
        let mut second_half = false;
        loop {
            Mono::delay(500.millis().into()).await;
            cx.local.alive_led.toggle();
            second_half = !second_half;
            if second_half {
                continue;
            }
            let (state, overruns) = cx
                .shared
                .device
                .lock(|d| (d.app().state().id(), d.app().overruns()));
            let (tx_dropped, tx_errors) = cx.shared.tx.lock(|tx| (tx.dropped_frames(), tx.dma_errors()));
            let (usb_open, usb_dropped, usb_discarded) = cx
                .shared
                .usb_tx
                .lock(|q| (q.is_open(), q.dropped_frames(), q.discarded_bytes()));
            defmt::info!(
                "state {} overruns {} tick max {} us | host port {} | rx ok {} frame err {} line err {} cmd dropped {} | uart tx dropped {} dma err {} | usb configured {} rx {} B tx dropped {} discarded {} B | out dropped {} | adc restarts {} | local home dropped {}",
                state as u8,
                overruns,
                TICK_MAX_US.load(Ordering::Relaxed),
                HOST_PORT.get().name(),
                FRAMES_OK.load(Ordering::Relaxed),
                FRAME_ERRORS.load(Ordering::Relaxed),
                RX_ERRORS.load(Ordering::Relaxed),
                CMD_DROPPED.load(Ordering::Relaxed),
                tx_dropped,
                tx_errors,
                usb_open,
                USB_RX_BYTES.load(Ordering::Relaxed),
                usb_dropped,
                usb_discarded,
                OUT_DROPPED.load(Ordering::Relaxed),
                ADC_RESTARTS.load(Ordering::Relaxed),
                HOME_DROPPED.load(Ordering::Relaxed),
            );
        }
    }
}
