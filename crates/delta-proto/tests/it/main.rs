//! The protocol's integration tests, one binary: round trips and wire
//! layout (`roundtrip`), byte streams with faults (`stream`), bounded
//! fuzzing of the decoder (`fuzz`), the device spec's conversions (`spec`).

mod common;
mod fuzz;
mod roundtrip;
mod spec;
mod stream;
