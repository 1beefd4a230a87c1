//! The pin map of the board, in this one file.
//!
//! Target: an STM32F407VG board of the STM32F4-Discovery class (MB997: 8 MHz
//! HSE crystal, ST-LINK/V2 on SWD, LEDs on PD12-PD15, user button on PA0,
//! LIS3DSH accelerometer on SPI1 (PA5-PA7, CS PE3), CS43L22 audio DAC on
//! I2C1 (PB6/PB9) + I2S3 (PA4, PC7, PC10, PC12, reset PD4), MP45DT02
//! microphone on PB10/PC3, USB OTG FS on PA9-PA12/PC0).
//!
//! The choices below stay clear of those parts wherever the timer's
//! alternate functions allow:
//!
//! | signal                     | pin          | peripheral (AF)        | Discovery notes                               |
//! |----------------------------|--------------|------------------------|-----------------------------------------------|
//! | encoder 0 A / B            | PA15 / PB3   | TIM2 CH1/CH2 (AF1), 32-bit | JTDI / SWO: free with SWD, SWO trace unused (defmt goes over RTT) |
//! | encoder 1 A / B            | PB4 / PB5    | TIM3 CH1/CH2 (AF2)     | NJTRST: free with SWD; PB5 free              |
//! | encoder 2 A / B            | PC6 / PC7    | TIM8 CH1/CH2 (AF3)     | PC7 also feeds the CS43L22 MCLK input (DAC held in reset, high-Z) |
//! | H-bridge 0 PWM / DIR       | PE9 / PE8    | TIM1 CH1 (AF1) / GPIO  | free                                          |
//! | H-bridge 1 PWM / DIR       | PE11 / PE10  | TIM1 CH2 (AF1) / GPIO  | free                                          |
//! | H-bridge 2 PWM / DIR       | PE13 / PE12  | TIM1 CH3 (AF1) / GPIO  | free                                          |
//! | H-bridge enable (all)      | PE15         | GPIO, high = enabled   | free; low while the app is in Fault          |
//! | force X / Y / Z            | PC1 / PC2 / PC4 | ADC1 IN11 / IN12 / IN14 | free (PC0 is the USB power switch, PC3 the microphone) |
//! | link TX / RX               | PA2 / PA3    | USART2 (AF7), 115200 8N1 | free                                        |
//! | status LED (alive, green)  | PD12         | GPIO                   | LD4 green                                     |
//! | fault LED (red)            | PD14         | GPIO                   | LD5 red                                       |
//!
//! Timers not on pins: TIM5 (32-bit) is the 1 MHz monotonic clock
//! (`now_us`, see `main.rs`), TIM7 (basic timer) raises the control tick.
//!
//! Why not the "obvious" encoder pins: TIM2 on PA0/PA1 would share PA0
//! with the user button (pull-down and RC filter on the Discovery); TIM3 on
//! PA6/PA7 is the accelerometer's SPI1; TIM4 on PD12/PD13 are two LEDs and
//! on PB6/PB7 the audio DAC's I2C pull-up. TIM8 is an advanced timer but its
//! encoder mode is the same as the general-purpose ones (16-bit counter).
//!
//! The encoder inputs get the internal pull-ups (≈40 kΩ) so that
//! open-collector encoders work; push-pull TTL encoders (HEDS-5540 style)
//! are fine with them too. Inputs are 5 V tolerant (FT pins) except PC1,
//! PC2, PC4 (analog, 3.3 V max).

use stm32f4xx_hal::gpio::{self, Analog, Output, PushPull};
use stm32f4xx_hal::pac;
use stm32f4xx_hal::qei::Qei;
use stm32f4xx_hal::timer::pwm::ErasedChannel;

/// Direction pin of an H-bridge (port E, number erased so the three motors
/// share one type).
pub type DirPin = gpio::gpioe::PEn<Output<PushPull>>;
/// H-bridge PWM channel (TIM1, channel number erased for the same reason).
pub type PwmPin = ErasedChannel<pac::TIM1>;
/// The common H-bridge enable (SLP/EN) pin.
pub type MotorEnablePin = gpio::PE15<Output<PushPull>>;
/// The green "alive" LED.
pub type AliveLed = gpio::PD12<Output<PushPull>>;
/// The red fault LED.
pub type FaultLed = gpio::PD14<Output<PushPull>>;
/// Force sensor analog inputs X, Y, Z.
pub type ForcePins = (gpio::PC1<Analog>, gpio::PC2<Analog>, gpio::PC4<Analog>);

/// Encoder 0 (leg 0): TIM2, 32-bit counter.
pub type Qei0 = Qei<pac::TIM2>;
/// Encoder 1 (leg 1): TIM3, 16-bit counter.
pub type Qei1 = Qei<pac::TIM3>;
/// Encoder 2 (leg 2): TIM8, 16-bit counter.
pub type Qei2 = Qei<pac::TIM8>;

/// PWM frequency of the H-bridges, Hz: 20 kHz, above hearing; TIM1 runs
/// from the 168 MHz APB2 timer clock, so the duty has 8400 steps.
pub const PWM_FREQUENCY_HZ: u32 = 20_000;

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
pub struct Pins {
    /// Encoder A/B pins per leg, in their timer's alternate function.
    pub encoders: EncoderPins,
    /// PWM output pins (TIM1 CH1..CH3) for legs 0..2.
    pub pwm: (
        gpio::PE9<gpio::Alternate<1>>,
        gpio::PE11<gpio::Alternate<1>>,
        gpio::PE13<gpio::Alternate<1>>,
    ),
    /// Direction pins for legs 0..2 (low at reset).
    pub dir: [DirPin; 3],
    /// H-bridge enable (low at reset = drivers off).
    pub motor_enable: MotorEnablePin,
    /// Force sensor inputs.
    pub force: ForcePins,
    /// USART2 TX, RX.
    pub link: (gpio::PA2<gpio::Alternate<7>>, gpio::PA3<gpio::Alternate<7>>),
    /// Green LED.
    pub alive_led: AliveLed,
    /// Red LED.
    pub fault_led: FaultLed,
}

/// Encoder pins (A = CH1, B = CH2 of each timer).
#[allow(missing_docs)]
pub struct EncoderPins {
    pub enc0: (gpio::PA15<gpio::Alternate<1>>, gpio::PB3<gpio::Alternate<1>>),
    pub enc1: (gpio::PB4<gpio::Alternate<2>>, gpio::PB5<gpio::Alternate<2>>),
    pub enc2: (gpio::PC6<gpio::Alternate<3>>, gpio::PC7<gpio::Alternate<3>>),
}

impl Pins {
    /// Configures the pins of the map above.
    pub fn new(p: Ports) -> Self {
        let Ports { a, b, c, d, e } = p;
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
            encoders,
            pwm: (
                e.pe9.into_alternate(),
                e.pe11.into_alternate(),
                e.pe13.into_alternate(),
            ),
            dir: [
                e.pe8.into_push_pull_output().erase_number(),
                e.pe10.into_push_pull_output().erase_number(),
                e.pe12.into_push_pull_output().erase_number(),
            ],
            motor_enable: e.pe15.into_push_pull_output(),
            force: (c.pc1.into_analog(), c.pc2.into_analog(), c.pc4.into_analog()),
            link: (a.pa2.into_alternate(), a.pa3.into_alternate()),
            alive_led: d.pd12.into_push_pull_output(),
            fault_led: d.pd14.into_push_pull_output(),
        }
    }
}
