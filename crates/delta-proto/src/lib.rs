//! Wire protocol between the delta-haptics device (firmware, QEMU image) and
//! the host (simulator, GUI, processor-in-the-loop driver).
//!
//! One crate shared by both ends, `no_std`, no allocation, no panics on any
//! input. A frame on the wire is
//!
//! ```text
//! COBS( postcard(message) ++ CRC-32(postcard(message)) as 4 bytes LE ) ++ 0x00
//! ```
//!
//! * [`message`]: the two message sets, [`HostMsg`] (host → device) and
//!   [`DeviceMsg`] (device → host), and their small enums.
//! * [`frame`]: [`encode_host`], [`encode_device`] (generic [`encode`]) and the
//!   one-frame [`decode_frame`].
//! * [`decoder`]: the streaming [`Decoder`], fed byte by byte or by slices,
//!   which resynchronises at every `0x00` and counts every outcome in
//!   [`DecoderStats`].
//! * [`seq`]: [`SeqTracker`], which turns sequence numbers into counts of lost
//!   and stale frames, and [`SeqCounter`] for the sending side.
//!
//! Frames are at most [`MAX_FRAME`] = 128 bytes including the delimiter;
//! processor-in-the-loop frames ([`HostMsg::SensorFrame`],
//! [`DeviceMsg::ActuationFrame`]) stay under 40 bytes.
//!
//! # Versioning
//! [`PROTOCOL_VERSION`] is exchanged in [`HostMsg::Hello`] and
//! [`DeviceMsg::HelloReply`] only. Both are variant 0 of their message set and
//! start with the [`ProtocolVersion`], a layout frozen for all versions, so a
//! peer of any version can read it. A peer with a different **major** version
//! is reported as [`ProtoError::VersionMismatch`] (the frame is otherwise
//! discarded); a different minor version is accepted.
//!
//! # Example
//! ```
//! use delta_proto::{encode_host, HostDecoder, HostMsg, StrategyId, MAX_FRAME};
//!
//! let mut wire = [0u8; MAX_FRAME];
//! let frame = encode_host(&HostMsg::SelectStrategy(StrategyId::Admittance), &mut wire).unwrap();
//!
//! let mut decoder = HostDecoder::<MAX_FRAME>::new();
//! let mut got = None;
//! for &byte in frame {
//!     if let Some(result) = decoder.feed(byte) {
//!         got = Some(result);
//!     }
//! }
//! assert_eq!(got, Some(Ok(HostMsg::SelectStrategy(StrategyId::Admittance))));
//! assert_eq!(decoder.stats().frames_ok, 1);
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

pub mod decoder;
pub mod error;
pub mod frame;
pub mod message;
pub mod seq;

pub use decoder::{DecodeIter, Decoder, DecoderStats, DeviceDecoder, HostDecoder};
pub use error::ProtoError;
pub use frame::{
    decode_frame, encode, encode_device, encode_host, CRC_LEN, MAX_FRAME, MAX_MESSAGE_LEN, MIN_PAYLOAD_LEN,
};
pub use message::{
    BoardId, DeviceMsg, FaultKind, HostMsg, ParamId, ProtocolVersion, StrategyId, WireMessage,
    DUTY_FULL_SCALE, PROTOCOL_VERSION,
};
pub use seq::{SeqCounter, SeqEvent, SeqTracker};
