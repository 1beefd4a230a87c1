//! The host link's board side: what the receive interrupts hand to the
//! command task (the bytes move in `serial.rs`). The messages, the replies
//! and the dispatch are `delta_proto`'s and `delta_controller`'s (shared
//! with the QEMU firmware and the host).

use delta_board_logic::timing::parse_hz;
pub use delta_controller::FIRMWARE_VERSION;
use delta_proto::{HostMsg, ProtoError};

/// Control tick rate this image is built for, Hz (`Config::tick_rate_hz`,
/// also the TIM7 rate, reported in `HelloReply`): `DELTA_TICK_RATE_HZ` at
/// build time (`DELTA_TICK_RATE_HZ=8000 cargo build --release`), 1000 when
/// unset. The period must be a whole number of µs (`tick_timer.rs`); the PWM
/// follows it (`delta_board_logic::timing::pwm_frequency_hz`).
pub const TICK_RATE_HZ: u32 = match option_env!("DELTA_TICK_RATE_HZ") {
    None => 1000,
    Some(text) => match parse_hz(text) {
        Some(rate) => rate,
        None => panic!("DELTA_TICK_RATE_HZ must be a rate in Hz, in decimal digits"),
    },
};

/// What the receive interrupts of both links (and the tick, for the local
/// Home) hand to the command task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Incoming {
    /// A frame as the decoder returned it (a message, a `Hello` of another
    /// protocol version, or an undecodable frame), for
    /// `delta_controller::session::Dispatcher`.
    Frame(Result<HostMsg, ProtoError>),
    /// The user button was held: a local `Command::Home` (from the tick).
    LocalHome,
}
