//! The record a fault handler leaves in RAM that survives a system reset
//! (the `.uninit` section: not zeroed by the start-up code), read and
//! cleared at the next boot so the reason of a reset can be reported.

/// Words of a stored record.
pub const WORDS: usize = 8;

const MAGIC: u32 = 0xDE1A_C0DE;

/// Why the firmware reset itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrashKind {
    /// A Rust panic. Words: file pointer, file length, line, column.
    Panic,
    /// A HardFault. Words: stacked PC, stacked LR, SCB CFSR, HFSR, BFAR.
    HardFault,
    /// The clock security system saw the HSE fail (NMI). Words: RCC CIR.
    ClockFailure,
    /// An interrupt without a handler. Words: IRQ number (as i16 → u32).
    UnexpectedInterrupt,
}

impl CrashKind {
    /// A short name for logs.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Panic => "panic",
            Self::HardFault => "HardFault",
            Self::ClockFailure => "clock failure (CSS)",
            Self::UnexpectedInterrupt => "unexpected interrupt",
        }
    }

    const fn code(self) -> u32 {
        match self {
            Self::Panic => 1,
            Self::HardFault => 2,
            Self::ClockFailure => 3,
            Self::UnexpectedInterrupt => 4,
        }
    }

    const fn from_code(code: u32) -> Option<Self> {
        match code {
            1 => Some(Self::Panic),
            2 => Some(Self::HardFault),
            3 => Some(Self::ClockFailure),
            4 => Some(Self::UnexpectedInterrupt),
            _ => None,
        }
    }
}

/// A crash record: what happened and five words of detail.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CrashRecord {
    /// What happened.
    pub kind: CrashKind,
    /// Detail, see [`CrashKind`].
    pub words: [u32; 5],
}

fn checksum(words: &[u32]) -> u32 {
    // FNV-1a over the bytes: any single bit flip changes it.
    let mut h = 0x811C_9DC5u32;
    for w in words {
        for b in w.to_le_bytes() {
            h = (h ^ u32::from(b)).wrapping_mul(0x0100_0193);
        }
    }
    h
}

impl CrashRecord {
    /// The stored form: magic, kind, words, checksum.
    pub fn encode(&self) -> [u32; WORDS] {
        let mut raw = [0u32; WORDS];
        raw[0] = MAGIC;
        raw[1] = self.kind.code();
        raw[2..7].copy_from_slice(&self.words);
        raw[7] = checksum(&raw[..7]);
        raw
    }

    /// The record in `raw`, if it is one (after power-on the RAM holds
    /// noise, which this rejects).
    pub fn decode(raw: &[u32; WORDS]) -> Option<Self> {
        if raw[0] != MAGIC || raw[7] != checksum(&raw[..7]) {
            return None;
        }
        let kind = CrashKind::from_code(raw[1])?;
        let mut words = [0u32; 5];
        words.copy_from_slice(&raw[2..7]);
        Some(Self { kind, words })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip() {
        for kind in [
            CrashKind::Panic,
            CrashKind::HardFault,
            CrashKind::ClockFailure,
            CrashKind::UnexpectedInterrupt,
        ] {
            let r = CrashRecord {
                kind,
                words: [0x0800_1234, 17, 662, 9, u32::MAX],
            };
            assert_eq!(CrashRecord::decode(&r.encode()), Some(r));
        }
    }

    #[test]
    fn noise_and_bit_flips_are_rejected() {
        let r = CrashRecord {
            kind: CrashKind::HardFault,
            words: [1, 2, 3, 4, 5],
        };
        let good = r.encode();
        for word in 0..WORDS {
            for bit in 0..32 {
                let mut bad = good;
                bad[word] ^= 1 << bit;
                assert_eq!(CrashRecord::decode(&bad), None, "word {word} bit {bit}");
            }
        }
        let mut lcg = 1u32;
        for _ in 0..10_000 {
            let mut noise = [0u32; WORDS];
            for w in noise.iter_mut() {
                lcg = lcg.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                *w = lcg;
            }
            assert_eq!(CrashRecord::decode(&noise), None);
        }
        assert_eq!(CrashRecord::decode(&[0; WORDS]), None);
    }
}
