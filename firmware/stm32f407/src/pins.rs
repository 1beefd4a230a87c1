//! The pin map of the board, in this one file.
//!
//! Target: an STM32F407VG board of the STM32F4-Discovery class (MB997: 8 MHz
//! HSE crystal, ST-LINK/V2 on SWD, LEDs on PD12-PD15, user button B1 on PA0,
//! LIS3DSH accelerometer on SPI1 (PA5-PA7, CS PE3), CS43L22 audio DAC on
//! I2C1 (PB6/PB9) + I2S3 (PA4, PC7, PC10, PC12, reset PD4), MP45DT02
//! microphone on PB10/PC3, USB OTG FS on PA9-PA12/PC0).
//!
//! The choices below stay clear of those parts wherever the timer's
//! alternate functions allow (alternate-function numbers from the
//! STM32F407 datasheet DS8626, table "Alternate function mapping"):
//!
//! | signal                     | pin          | peripheral (AF)        | Discovery notes                               |
//! |----------------------------|--------------|------------------------|-----------------------------------------------|
//! | encoder 0 A / B            | PA15 / PB3   | TIM2 CH1/CH2 (AF1), 32-bit | JTDI / SWO: free with SWD, SWO trace unused (defmt goes over RTT) |
//! | encoder 1 A / B            | PB4 / PB5    | TIM3 CH1/CH2 (AF2)     | NJTRST: free with SWD; PB5 free              |
//! | encoder 2 A / B            | PC6 / PC7    | TIM8 CH1/CH2 (AF3)     | PC7 also feeds the CS43L22 MCLK input (DAC held in reset, high-Z) |
//! | H-bridge 0 PWM / DIR       | PE14 / PE8   | TIM1 CH4 (AF1) / GPIO  | free                                          |
//! | H-bridge 1 PWM / DIR       | PE11 / PE10  | TIM1 CH2 (AF1) / GPIO  | free                                          |
//! | H-bridge 2 PWM / DIR       | PE13 / PE12  | TIM1 CH3 (AF1) / GPIO  | free                                          |
//! | H-bridge enable (all)      | PE15         | GPIO, high = enabled   | free                                          |
//! | break: driver fault + E-stop | PB12       | TIM1 BKIN (AF1), active low | free                                     |
//! | home button                | PA0          | GPIO input, high = pressed | user button B1 (on-board pull-down and RC) |
//! | force X / Y / Z            | PC1 / PC2 / PC4 | ADC1 IN11 / IN12 / IN14 | free (PC0 is the USB power switch, PC3 the microphone) |
//! | link TX / RX               | PA2 / PA3    | USART2 (AF7), 115200 8N1 | free                                        |
//! | USB D− / D+                | PA11 / PA12  | OTG-FS (AF10), CDC-ACM | micro-USB CN5 (USB OTG FS)                   |
//! | USB power switch enable    | PC0          | GPIO output, high      | STMPS2141 EN, active low: high = the board never drives CN5's VBUS |
//! | status LED (alive, green)  | PD12         | GPIO                   | LD4 green                                     |
//! | fault LED (red)            | PD14         | GPIO                   | LD5 red                                       |
//!
//! TIM1 CH1 is not on a pin: it is the ADC trigger at the centre of the
//! PWM pulse (see `pwm.rs`); PE9 (its pin) is an output held low. Timers
//! not on pins: TIM5 (32-bit) is the 1 MHz monotonic clock (`now_us`), TIM7
//! raises the control tick.
//!
//! **Driver inputs from reset.** From reset until [`Pins::new`] runs (the
//! first thing `init` does, a few µs after the reset vector) every GPIO is
//! a floating input (RM0090 §8.3.1 "General-purpose I/O (GPIO)": reset
//! state input floating, except the debug pins). The H-bridge inputs PWM
//! (PE14, PE11, PE13), DIR (PE8, PE10, PE12) and EN (PE15) therefore need
//! **external pull-downs (10 kΩ to GND)** on the wiring, so that a board in
//! reset, held by the debugger or unpowered logic never enables a driver.
//! [`Pins::new`] then drives them low before anything else is set up; the
//! PWM pins are handed to TIM1 only after its idle level is defined
//! (`pwm.rs`).
//!
//! Why not the "obvious" encoder pins: TIM2 on PA0/PA1 would share PA0
//! with the user button (pull-down and RC filter on the Discovery); TIM3 on
//! PA6/PA7 is the accelerometer's SPI1; TIM4 on PD12/PD13 are two LEDs and
//! on PB6/PB7 the audio DAC's I2C pull-up. TIM8 is an advanced timer but its
//! encoder mode is the same as the general-purpose ones (16-bit counter).
//! PWM channel 1 moved from PE9 to CH4 on PE14 so that CH1 can trigger the
//! ADC (the regular group of ADC1 can only be triggered by TIM1 CC1-CC3,
//! RM0090 §13.6 "Conversion on external trigger", table "External trigger
//! for regular channels").
//!
//! The encoder inputs get the internal pull-ups (≈40 kΩ) so that
//! open-collector encoders work; push-pull TTL encoders (HEDS-5540 style)
//! are fine with them too. Inputs are 5 V tolerant (FT pins) except PC1,
//! PC2, PC4 (analog, 3.3 V max).

use delta_board_logic::timing::pwm_frequency_hz;
use stm32f4xx_hal::gpio::{self, Analog, Input, Output, PinState, PushPull, Speed};

use crate::link::TICK_RATE_HZ;

/// Direction pin of an H-bridge (port E, number erased so the three motors
/// share one type).
pub type DirPin = gpio::gpioe::PEn<Output<PushPull>>;
/// The common H-bridge enable (SLP/EN) pin.
pub type MotorEnablePin = gpio::PE15<Output<PushPull>>;
/// The green "alive" LED.
pub type AliveLed = gpio::PD12<Output<PushPull>>;
/// The red fault LED.
pub type FaultLed = gpio::PD14<Output<PushPull>>;
/// The home button (B1).
pub type HomeButton = gpio::PA0<Input>;
/// Force sensor analog inputs X, Y, Z.
pub type ForcePins = (gpio::PC1<Analog>, gpio::PC2<Analog>, gpio::PC4<Analog>);
/// The PWM pins of legs 0, 1, 2 while they are still GPIO outputs (low).
pub type PwmGpio = (
    gpio::PE14<Output<PushPull>>,
    gpio::PE11<Output<PushPull>>,
    gpio::PE13<Output<PushPull>>,
);
/// The PWM pins of legs 0, 1, 2 once TIM1 drives them (AF1).
pub type PwmPins = (
    gpio::PE14<gpio::Alternate<1>>,
    gpio::PE11<gpio::Alternate<1>>,
    gpio::PE13<gpio::Alternate<1>>,
);
/// The TIM1 break input (AF1, internal pull-down: an unwired loop breaks).
pub type BreakPin = gpio::PB12<gpio::Alternate<1>>;
/// USART2 TX, RX.
pub type LinkPins = (gpio::PA2<gpio::Alternate<7>>, gpio::PA3<gpio::Alternate<7>>);
/// OTG-FS D−, D+.
pub type UsbPins = (gpio::PA11<gpio::Alternate<10>>, gpio::PA12<gpio::Alternate<10>>);
/// Enable of the Discovery's VBUS power switch (STMPS2141, active low),
/// for USB host mode only: held high, so the board never drives VBUS on
/// CN5 (ST's STM32F4-Discovery USB host BSP enables it by driving PC0 low).
pub type UsbPowerSwitch = gpio::PC0<Output<PushPull>>;

/// TIM1 channel (1-4) of each leg's PWM: legs 0, 1, 2 on CH4, CH2, CH3.
pub const PWM_CHANNEL: [usize; 3] = [4, 2, 3];

/// PWM frequency of the H-bridges, Hz: 20 kHz (above hearing) at a tick of
/// 1, 2 or 4 kHz, 24 kHz at 8 kHz (a whole number of PWM periods per tick:
/// `delta_board_logic::timing::pwm_frequency_hz`). TIM1 counts up and down
/// at the 168 MHz APB2 timer clock, so the duty has 4200 steps at 20 kHz,
/// 3500 at 24 kHz.
pub const PWM_FREQUENCY_HZ: u32 = pwm_frequency_hz(TICK_RATE_HZ);

/// Link baud rate (8N1).
pub const LINK_BAUD: u32 = 115_200;

/// Motors wired the other way round (direction pin level inverted), per leg.
pub const MOTOR_INVERTED: [bool; 3] = [false, false, false];

/// GPIO ports handed to [`Pins::new`].
#[allow(missing_docs)]
pub struct Ports {
    pub a: gpio::gpioa::Parts,
    pub b: gpio::gpiob::Parts,
    pub c: gpio::gpioc::Parts,
    pub d: gpio::gpiod::Parts,
    pub e: gpio::gpioe::Parts,
}

/// Every pin the firmware uses, configured, grouped by function.
#[derive(Debug)]
pub struct Pins {
    /// Direction pins for legs 0..2 (low).
    pub dir: [DirPin; 3],
    /// H-bridge enable (low = drivers off).
    pub motor_enable: MotorEnablePin,
    /// PWM pins, still GPIO outputs driven low.
    pub pwm: PwmGpio,
    /// PE9, TIM1 CH1's pin, kept low (CH1 only triggers the ADC).
    pub unused_pwm: gpio::PE9<Output<PushPull>>,
    /// The break input.
    pub break_in: BreakPin,
    /// The home button.
    pub home_button: HomeButton,
    /// Encoder A/B pins per leg, in their timer's alternate function.
    pub encoders: EncoderPins,
    /// Force sensor inputs.
    pub force: ForcePins,
    /// USART2 TX, RX.
    pub link: LinkPins,
    /// OTG-FS D−, D+.
    pub usb: UsbPins,
    /// The VBUS power switch's enable, high (off).
    pub usb_power_switch: UsbPowerSwitch,
    /// Green LED.
    pub alive_led: AliveLed,
    /// Red LED.
    pub fault_led: FaultLed,
}

/// Encoder pins (A = CH1, B = CH2 of each timer).
#[allow(missing_docs)]
#[derive(Debug)]
pub struct EncoderPins {
    pub enc0: (gpio::PA15<gpio::Alternate<1>>, gpio::PB3<gpio::Alternate<1>>),
    pub enc1: (gpio::PB4<gpio::Alternate<2>>, gpio::PB5<gpio::Alternate<2>>),
    pub enc2: (gpio::PC6<gpio::Alternate<3>>, gpio::PC7<gpio::Alternate<3>>),
}

impl core::fmt::Debug for Ports {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Ports").finish_non_exhaustive()
    }
}

impl Pins {
    /// Configures the pins of the map above, the H-bridge inputs first
    /// (each output's data register is written low before its mode
    /// becomes output, so no pin ever drives high).
    pub fn new(p: Ports) -> Self {
        let Ports { a, b, c, d, e } = p;
        let low = PinState::Low;
        let motor_enable = e.pe15.into_push_pull_output_in_state(low);
        let dir = [
            e.pe8.into_push_pull_output_in_state(low).erase_number(),
            e.pe10.into_push_pull_output_in_state(low).erase_number(),
            e.pe12.into_push_pull_output_in_state(low).erase_number(),
        ];
        let pwm = (
            e.pe14.into_push_pull_output_in_state(low),
            e.pe11.into_push_pull_output_in_state(low),
            e.pe13.into_push_pull_output_in_state(low),
        );
        let unused_pwm = e.pe9.into_push_pull_output_in_state(low);
        let encoders = EncoderPins {
            enc0: (
                a.pa15.internal_pull_up(true).into_alternate(),
                b.pb3.internal_pull_up(true).into_alternate(),
            ),
            enc1: (
                b.pb4.internal_pull_up(true).into_alternate(),
                b.pb5.internal_pull_up(true).into_alternate(),
            ),
            enc2: (
                c.pc6.internal_pull_up(true).into_alternate(),
                c.pc7.internal_pull_up(true).into_alternate(),
            ),
        };
        Self {
            dir,
            motor_enable,
            pwm,
            unused_pwm,
            break_in: b.pb12.internal_pull_down(true).into_alternate(),
            home_button: a.pa0.into_floating_input(),
            encoders,
            force: (c.pc1.into_analog(), c.pc2.into_analog(), c.pc4.into_analog()),
            link: (a.pa2.into_alternate(), a.pa3.into_alternate()),
            usb: (
                a.pa11.into_alternate().speed(Speed::VeryHigh),
                a.pa12.into_alternate().speed(Speed::VeryHigh),
            ),
            usb_power_switch: c.pc0.into_push_pull_output_in_state(PinState::High),
            alive_led: d.pd12.into_push_pull_output(),
            fault_led: d.pd14.into_push_pull_output(),
        }
    }
}
