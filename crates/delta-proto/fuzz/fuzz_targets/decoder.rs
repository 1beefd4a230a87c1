//! cargo-fuzz target: arbitrary bytes, fed in arbitrary chunks to the host
//! and device decoders (full-size and tiny buffers). Checks that nothing
//! panics, that the statistics count exactly one outcome per yielded result,
//! and that every decoded message survives a re-encode → decode round trip.
//!
//! Run from `crates/delta-proto/fuzz`: `cargo +nightly fuzz run decoder`.
#![no_main]

use delta_proto::{encode, Decoder, DeviceMsg, HostMsg, WireMessage, MAX_FRAME};
use libfuzzer_sys::fuzz_target;

fn run<M: WireMessage + core::fmt::Debug + PartialEq, const N: usize>(data: &[u8], chunk: usize) {
    let mut dec = Decoder::<M, N>::new();
    let mut yielded: u32 = 0;
    for piece in data.chunks(chunk) {
        for result in dec.feed_slice(piece) {
            yielded += 1;
            if let Ok(msg) = result {
                let mut buf = [0u8; MAX_FRAME];
                let frame = encode(&msg, &mut buf).expect("a decoded message re-encodes");
                let mut again = Decoder::<M, MAX_FRAME>::new();
                let mut back = again.feed_slice(frame);
                let first = back.next().expect("one frame").expect("re-encoded frame decodes");
                assert!(back.next().is_none());
                let mut buf2 = [0u8; MAX_FRAME];
                assert_eq!(encode(&first, &mut buf2).expect("re-encodes"), frame);
            }
        }
    }
    if dec.abort_partial().is_some() {
        yielded += 1;
    }
    assert_eq!(dec.stats().frames_seen(), yielded);
    assert_eq!(dec.pending_len(), 0);
}

fuzz_target!(|data: &[u8]| {
    // First byte picks the chunk size, the rest is the stream.
    let (chunk, stream) = match data.split_first() {
        Some((&c, rest)) => (usize::from(c).max(1), rest),
        None => (1, data),
    };
    run::<HostMsg, MAX_FRAME>(stream, chunk);
    run::<DeviceMsg, MAX_FRAME>(stream, chunk);
    run::<HostMsg, 8>(stream, chunk);
    run::<DeviceMsg, 8>(stream, chunk);
});
