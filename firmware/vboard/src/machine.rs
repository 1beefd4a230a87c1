//! The core: unicorn's Cortex-M4F with the memory map, an NVIC and the
//! exception entry and return (unicorn has neither), and the run loop that
//! advances the peripherals between instruction slices.

use std::fmt;

use unicorn_engine::unicorn_const::{Arch, Mode, Prot};
use unicorn_engine::{RegisterARM, Unicorn};

use crate::periph::{Events, Memory, Peripherals, VREFINT_CAL};

const FLASH: u64 = 0x0800_0000;
const FLASH_SIZE: u64 = 1 << 20;
const SRAM: u64 = 0x2000_0000;
const SRAM_SIZE: u64 = 128 << 10;
const CCM: u64 = 0x1000_0000;
const SYSTEM: u64 = 0x1FFF_0000;
/// Where the hang injection's `b .` is (CCM RAM).
const HANG_AT: u64 = CCM;
/// Where the fault injection's `udf #0` is (CCM RAM).
const FAULT_AT: u64 = CCM + 2;
const PERIPH: u64 = 0x4000_0000;
const PERIPH_SIZE: u64 = 0x0008_0000;
const AHB2: u64 = 0x5000_0000;
const AHB2_SIZE: u64 = 0x0006_1000;
/// The peripherals' bit-band alias (RM0090 §2.3.3): one word per bit.
const BITBAND: u64 = 0x4200_0000;
const BITBAND_SIZE: u64 = 0x0200_0000;
const PPB: u64 = 0xE000_0000;
const PPB_SIZE: u64 = 0x0010_0000;

/// VREFINT_CAL's address in the system memory (DS8626 §6.3.22).
const VREFINT_CAL_ADDR: u64 = 0x1FFF_7A2A;

const NVIC_ISER: u32 = 0xE000_E100;
const NVIC_ICER: u32 = 0xE000_E180;
const NVIC_ISPR: u32 = 0xE000_E200;
const NVIC_ICPR: u32 = 0xE000_E280;
const NVIC_IABR: u32 = 0xE000_E300;
const NVIC_IPR: u32 = 0xE000_E400;
const SCB_ICSR: u32 = 0xE000_ED04;
const SCB_VTOR: u32 = 0xE000_ED08;
const SCB_AIRCR: u32 = 0xE000_ED0C;
const NVIC_STIR: u32 = 0xE000_EF00;
const DWT_CYCCNT: u32 = 0xE000_1004;

const IRQS: usize = 82;
const HARD_FAULT: u32 = 3;
const SYSTICK: u32 = 15;
/// SCB SHPR1-3: the system handlers' priority bytes.
const SCB_SHPR: std::ops::RangeInclusive<u32> = 0xE000_ED18..=0xE000_ED20;
/// The unicorn (QEMU) exception number of an exception return.
const EXCP_EXCEPTION_EXIT: u32 = 8;

/// The FP registers of an extended exception frame (S0-S15), in stack
/// order (ARMv7-M ARM B1.5.7).
const FP_CALLER_SAVED: [RegisterARM; 16] = [
    RegisterARM::S0,
    RegisterARM::S1,
    RegisterARM::S2,
    RegisterARM::S3,
    RegisterARM::S4,
    RegisterARM::S5,
    RegisterARM::S6,
    RegisterARM::S7,
    RegisterARM::S8,
    RegisterARM::S9,
    RegisterARM::S10,
    RegisterARM::S11,
    RegisterARM::S12,
    RegisterARM::S13,
    RegisterARM::S14,
    RegisterARM::S15,
];

/// A fault injected into the next control tick (the image stays
/// unmodified: the tick's handler is replaced, at entry, by code in CCM
/// RAM).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Injection {
    /// The tick never returns (`b .`): only the IWDG gets the board out.
    Hang,
    /// The tick faults (`udf #0`): the HardFault handler's safe state, then
    /// its reset.
    Fault,
}

/// Why [`Board::run_until`] stopped short.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Stop {
    /// A fault inside the HardFault handler (the core would lock up).
    Lockup { pc: u32 },
}

/// What can go wrong loading or running the image.
#[derive(Debug)]
pub enum BoardError {
    /// The ELF could not be read or is not a 32-bit ARM image.
    Elf(String),
    /// unicorn refused a setup step.
    Unicorn(&'static str, unicorn_engine::unicorn_const::uc_error),
}

impl fmt::Display for BoardError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BoardError::Elf(why) => write!(f, "cannot load the ELF: {why}"),
            BoardError::Unicorn(step, e) => write!(f, "unicorn: {step}: {e:?}"),
        }
    }
}

impl std::error::Error for BoardError {}

/// NVIC and system control state.
#[derive(Debug)]
struct Nvic {
    enabled: [bool; IRQS],
    pending: [bool; IRQS],
    priority: [u8; IRQS],
    /// Active exception numbers, innermost last.
    active: Vec<u32>,
    vtor: u32,
    hard_fault_pending: bool,
    systick_pending: bool,
}

impl Default for Nvic {
    fn default() -> Self {
        Self {
            enabled: [false; IRQS],
            pending: [false; IRQS],
            priority: [0; IRQS],
            active: Vec::new(),
            vtor: 0,
            hard_fault_pending: false,
            systick_pending: false,
        }
    }
}

/// The state the hooks share (unicorn's user data).
#[derive(Debug)]
pub struct Hw {
    periph: Box<Peripherals>,
    nvic: Nvic,
    /// Slice end: the code hook stops here.
    stop_at: u64,
    /// Stop at the next instruction (an interrupt was pended).
    stop_now: bool,
    /// The core reached the idle loop's WFI.
    sleeping: bool,
    /// An exception return was requested (EXC_RETURN in PC).
    exc_return: Option<u32>,
    /// A reset was requested (AIRCR.SYSRESETREQ).
    reset_request: bool,
    /// A fault the core raised (undefined instruction, bad access).
    fault: bool,
    wfi: Vec<u64>,
    /// The image's code, for decoding block lengths: (base, bytes).
    code: Vec<(u32, Vec<u8>)>,
    /// Instructions executed with each exception innermost, by exception
    /// number (the handlers' own cost; preempting ones counted apart).
    handler_instructions: Vec<u64>,
    /// Instructions executed per block address (`VBOARD_PROFILE`).
    profile: Option<std::collections::HashMap<u32, u64>>,
    /// Instructions per translation block, by its address.
    block_instructions: std::collections::HashMap<u32, u32>,
}

/// Instructions in the `size` bytes of Thumb code at `addr`.
fn count_instructions(code: &[(u32, Vec<u8>)], addr: u32, size: u32) -> u32 {
    let Some((base, bytes)) = code
        .iter()
        .find(|(b, v)| (*b..*b + v.len() as u32).contains(&addr))
    else {
        return size.div_ceil(2).max(1);
    };
    let mut off = (addr - base) as usize;
    let end = off + size as usize;
    let mut n = 0;
    while off < end {
        let hw1 = bytes
            .get(off..off + 2)
            .map_or(0, |b| u16::from_le_bytes([b[0], b[1]]));
        off += if hw1 >> 11 >= 0b11101 { 4 } else { 2 };
        n += 1;
    }
    n.max(1)
}

/// The virtual board.
pub struct Board {
    uc: Unicorn<'static, Hw>,
    image: Vec<(u64, Vec<u8>)>,
    /// Instructions executed (= core cycles not asleep).
    pub instructions: u64,
    /// Exceptions taken, by exception number.
    pub exceptions: [u64; 16 + IRQS],
    /// Resets after the power-on one: (watchdog, software).
    pub resets: (u32, u32),
    /// The defmt-rtt control block (`_SEGGER_RTT`), if the image has one.
    rtt: Option<u32>,
    /// The injection for the next control tick (TIM7).
    pub inject: Option<Injection>,
    /// The board's outputs when the last reset came (what the safe state
    /// left).
    pub outputs_at_reset: Option<crate::periph::Outputs>,
    /// A second peripheral set, swapped in while the real one moves DMA
    /// data through unicorn's memory.
    spare: Option<Box<Peripherals>>,
}

impl fmt::Debug for Board {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Board")
            .field("instructions", &self.instructions)
            .finish_non_exhaustive()
    }
}

fn uc_err(step: &'static str) -> impl Fn(unicorn_engine::unicorn_const::uc_error) -> BoardError {
    move |e| BoardError::Unicorn(step, e)
}

/// Loadable segments: (physical address, bytes).
type Segments = Vec<(u64, Vec<u8>)>;

/// Loadable segments (physical address, bytes) and the addresses of the
/// WFI instructions inside the idle loop (its symbol).
fn parse_elf(data: &[u8]) -> Result<(Segments, Vec<u64>, Option<u32>), BoardError> {
    let bad = |why: &str| BoardError::Elf(why.to_string());
    if data.len() < 52 || &data[..4] != b"\x7fELF" || data[4] != 1 || data[5] != 1 {
        return Err(bad("not a 32-bit little-endian ELF"));
    }
    let u16_at = |o: usize| {
        data.get(o..o + 2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]) as usize)
    };
    let u32_at = |o: usize| {
        data.get(o..o + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let trunc = || bad("truncated");
    if u16_at(18).ok_or_else(trunc)? != 40 {
        return Err(bad("not an ARM image"));
    }
    let (phoff, phentsize, phnum) = (
        u32_at(28).ok_or_else(trunc)?,
        u16_at(42).ok_or_else(trunc)?,
        u16_at(44).ok_or_else(trunc)?,
    );
    let mut segments = Vec::new();
    for i in 0..phnum {
        let h = phoff + i * phentsize;
        if u32_at(h).ok_or_else(trunc)? != 1 {
            continue; // PT_LOAD only
        }
        let (off, paddr, filesz) = (
            u32_at(h + 4).ok_or_else(trunc)?,
            u32_at(h + 12).ok_or_else(trunc)?,
            u32_at(h + 16).ok_or_else(trunc)?,
        );
        if filesz == 0 {
            continue;
        }
        let bytes = data.get(off..off + filesz).ok_or_else(trunc)?.to_vec();
        segments.push((paddr as u64, bytes));
    }
    // Symbols: the idle function's WFIs.
    let (shoff, shentsize, shnum) = (
        u32_at(32).ok_or_else(trunc)?,
        u16_at(46).ok_or_else(trunc)?,
        u16_at(48).ok_or_else(trunc)?,
    );
    let mut wfi = Vec::new();
    let mut rtt = None;
    for i in 0..shnum {
        let h = shoff + i * shentsize;
        if u32_at(h + 4).ok_or_else(trunc)? != 2 {
            continue; // SHT_SYMTAB
        }
        let (off, size, link, entsize) = (
            u32_at(h + 16).ok_or_else(trunc)?,
            u32_at(h + 20).ok_or_else(trunc)?,
            u32_at(h + 24).ok_or_else(trunc)?,
            u32_at(h + 36).ok_or_else(trunc)?,
        );
        let strtab = u32_at(shoff + link * shentsize + 16).ok_or_else(trunc)?;
        for s in (off..off + size).step_by(entsize.max(16)) {
            let name_off = u32_at(s).ok_or_else(trunc)?;
            let value = u32_at(s + 4).ok_or_else(trunc)? & !1;
            let sym_size = u32_at(s + 8).ok_or_else(trunc)?;
            let name: Vec<u8> = data
                .get(strtab + name_off..)
                .unwrap_or(&[])
                .iter()
                .take_while(|&&b| b != 0)
                .copied()
                .collect();
            let name = String::from_utf8_lossy(&name);
            if name == "_SEGGER_RTT" {
                rtt = Some(value as u32);
            }
            if name.contains("app4idle") || name.ends_with("::idle") || name == "idle" {
                for (base, bytes) in &segments {
                    let base = *base as usize;
                    if value >= base && value + sym_size <= base + bytes.len() {
                        for a in (value..value + sym_size).step_by(2) {
                            if bytes.get(a - base..a - base + 2) == Some(&[0x30, 0xBF]) {
                                wfi.push(a as u64);
                            }
                        }
                    }
                }
            }
        }
    }
    Ok((segments, wfi, rtt))
}

struct UcMem<'u, 'a>(&'u mut Unicorn<'a, Hw>);

impl Memory for UcMem<'_, '_> {
    fn read_u8(&mut self, addr: u32) -> u8 {
        let mut b = [0u8];
        let _ = self.0.mem_read(u64::from(addr), &mut b);
        b[0]
    }
    fn write_u16(&mut self, addr: u32, v: u16) {
        let _ = self.0.mem_write(u64::from(addr), &v.to_le_bytes());
    }
    fn write_u8(&mut self, addr: u32, v: u8) {
        let _ = self.0.mem_write(u64::from(addr), &[v]);
    }
}

fn merge(old: u32, offset_in_word: u32, size: usize, v: u64) -> u32 {
    if size >= 4 {
        return v as u32;
    }
    let shift = 8 * offset_in_word;
    let mask = (((1u64 << (8 * size)) - 1) as u32) << shift;
    (old & !mask) | (((v as u32) << shift) & mask)
}

fn ppb_read(hw: &mut Hw, a: u32) -> u32 {
    let n = &hw.nvic;
    let word = |bits: &[bool; IRQS], i: u32| -> u32 {
        (0..32)
            .filter(|b| bits.get((i * 32 + b) as usize).copied().unwrap_or(false))
            .fold(0, |w, b| w | 1 << b)
    };
    match a {
        _ if (NVIC_ISER..NVIC_ISER + 32).contains(&a) || (NVIC_ICER..NVIC_ICER + 32).contains(&a) => {
            word(&n.enabled, (a & 0x1F) / 4)
        }
        _ if (NVIC_ISPR..NVIC_ISPR + 32).contains(&a) || (NVIC_ICPR..NVIC_ICPR + 32).contains(&a) => {
            word(&n.pending, (a & 0x1F) / 4)
        }
        _ if (NVIC_IABR..NVIC_IABR + 32).contains(&a) => {
            let i = (a & 0x1F) / 4;
            (0..32)
                .filter(|b| n.active.contains(&(16 + i * 32 + b)))
                .fold(0, |w, b| w | 1 << b)
        }
        _ if (NVIC_IPR..NVIC_IPR + IRQS as u32).contains(&a) => {
            let i = (a - NVIC_IPR) as usize;
            (0..4).fold(0, |w, k| {
                w | u32::from(n.priority.get(i + k).copied().unwrap_or(0)) << (8 * k)
            })
        }
        SCB_ICSR => n.active.last().copied().unwrap_or(0),
        SCB_VTOR => n.vtor,
        SCB_AIRCR => 0xFA05_0000,
        DWT_CYCCNT => hw.periph.cycles as u32,
        // DBGMCU and the rest of the PPB: the peripherals' storage.
        _ => hw.periph.read(a),
    }
}

fn ppb_write(hw: &mut Hw, a: u32, v: u32, size: usize) {
    let n = &mut hw.nvic;
    let each = |bits: &mut [bool; IRQS], i: u32, v: u32, set: bool| {
        for b in 0..32 {
            if v & (1 << b) != 0 {
                if let Some(x) = bits.get_mut((i * 32 + b) as usize) {
                    *x = set;
                }
            }
        }
    };
    match a {
        _ if (NVIC_ISER..NVIC_ISER + 32).contains(&a) => each(&mut n.enabled, (a & 0x1F) / 4, v, true),
        _ if (NVIC_ICER..NVIC_ICER + 32).contains(&a) => each(&mut n.enabled, (a & 0x1F) / 4, v, false),
        _ if (NVIC_ISPR..NVIC_ISPR + 32).contains(&a) => {
            each(&mut n.pending, (a & 0x1F) / 4, v, true);
            hw.stop_now = true;
        }
        _ if (NVIC_ICPR..NVIC_ICPR + 32).contains(&a) => each(&mut n.pending, (a & 0x1F) / 4, v, false),
        _ if (NVIC_IPR..NVIC_IPR + IRQS as u32).contains(&a) => {
            let i = (a - NVIC_IPR) as usize;
            for k in 0..size.min(4) {
                if let Some(p) = n.priority.get_mut(i + k) {
                    // 4 implemented bits (RM0090 §10.1: 16 levels).
                    *p = ((v >> (8 * k)) as u8) & 0xF0;
                }
            }
        }
        NVIC_STIR => {
            if let Some(p) = n.pending.get_mut((v & 0x1FF) as usize) {
                *p = true;
                hw.stop_now = true;
            }
        }
        SCB_VTOR => n.vtor = v & !0x7F,
        SCB_AIRCR => {
            if v >> 16 == 0x05FA && v & 0b100 != 0 {
                hw.reset_request = true;
                hw.stop_now = true;
            }
        }
        _ => {
            let mut ev = Events::default();
            hw.periph.write(a, v, &mut ev);
        }
    }
}

fn periph_read(hw: &mut Hw, a: u32, size: usize) -> u64 {
    let word = a & !3;
    let v = if (PPB as u32..(PPB + PPB_SIZE) as u32).contains(&word) {
        ppb_read(hw, word)
    } else {
        hw.periph.read(word)
    };
    let v = v >> (8 * (a & 3));
    if size >= 4 {
        u64::from(v)
    } else {
        u64::from(v) & ((1 << (8 * size)) - 1)
    }
}

fn periph_write(hw: &mut Hw, a: u32, size: usize, v: u64) {
    let word = a & !3;
    if (PPB as u32..(PPB + PPB_SIZE) as u32).contains(&word) {
        if (NVIC_IPR..NVIC_IPR + IRQS as u32).contains(&word) {
            ppb_write(hw, a, v as u32, size);
            return;
        }
        // The priority bytes of the system handlers keep their neighbours.
        let old = if SCB_SHPR.contains(&word) {
            hw.periph.read(word)
        } else {
            0
        };
        ppb_write(hw, word, merge(old, a & 3, size, v), 4);
        return;
    }
    let old = hw.periph.read(word);
    let merged = merge(old, a & 3, size, v);
    let mut ev = Events::default();
    hw.periph.write(word, merged, &mut ev);
    if !ev.irqs.is_empty() {
        for i in ev.irqs {
            if let Some(p) = hw.nvic.pending.get_mut(i as usize) {
                *p = true;
            }
        }
        hw.stop_now = true;
    }
}

/// The peripheral byte and bit a bit-band alias address stands for.
fn bitband(a: u32) -> (u32, u32) {
    let off = a - BITBAND as u32;
    (PERIPH as u32 + off / 32, (off % 32) / 4)
}

fn bitband_read(hw: &mut Hw, a: u32) -> u64 {
    let (byte, bit) = bitband(a);
    (periph_read(hw, byte, 1) >> bit) & 1
}

fn bitband_write(hw: &mut Hw, a: u32, v: u64) {
    let (byte, bit) = bitband(a);
    let old = periph_read(hw, byte, 1);
    let new = if v & 1 != 0 {
        old | 1 << bit
    } else {
        old & !(1 << bit)
    };
    periph_write(hw, byte, 1, new);
}

impl Board {
    /// Loads the ELF image at `path` and powers the board on.
    pub fn load(path: &std::path::Path) -> Result<Self, BoardError> {
        let data = std::fs::read(path).map_err(|e| BoardError::Elf(format!("{}: {e}", path.display())))?;
        let (image, wfi, rtt) = parse_elf(&data)?;
        if wfi.is_empty() {
            return Err(BoardError::Elf(
                "no WFI found in the idle loop (is this the stm32f407 image?)".into(),
            ));
        }
        let hw = Hw {
            periph: Box::new(Peripherals::new()),
            nvic: Nvic::default(),
            stop_at: 0,
            stop_now: false,
            sleeping: false,
            exc_return: None,
            reset_request: false,
            fault: false,
            code: image
                .iter()
                .filter(|(b, _)| (FLASH..FLASH + FLASH_SIZE).contains(b))
                .map(|(b, v)| (*b as u32, v.clone()))
                .collect(),
            block_instructions: std::collections::HashMap::new(),
            handler_instructions: vec![0; 16 + IRQS],
            profile: std::env::var_os("VBOARD_PROFILE").map(|_| std::collections::HashMap::new()),
            wfi,
        };
        let mut uc =
            Unicorn::new_with_data(Arch::ARM, Mode::THUMB | Mode::MCLASS, hw).map_err(uc_err("new"))?;
        uc.ctl_set_cpu_model(unicorn_engine::ArmCpuModel::CORTEX_M4 as i32)
            .map_err(uc_err("cpu model"))?;
        uc.mem_map(0, FLASH_SIZE, Prot::READ | Prot::EXEC)
            .map_err(uc_err("boot alias"))?;
        uc.mem_map(FLASH, FLASH_SIZE, Prot::READ | Prot::EXEC)
            .map_err(uc_err("flash"))?;
        uc.mem_map(SRAM, SRAM_SIZE, Prot::ALL).map_err(uc_err("sram"))?;
        // CCM RAM (unused by the firmware) also holds the fault injections'
        // code: `b .` (a tick that never returns) and `udf #0` (a fault).
        uc.mem_map(CCM, 64 << 10, Prot::ALL).map_err(uc_err("ccm"))?;
        uc.mem_write(HANG_AT, &[0xFE, 0xE7])
            .map_err(uc_err("hang injection"))?;
        uc.mem_write(FAULT_AT, &[0x00, 0xDE])
            .map_err(uc_err("fault injection"))?;
        uc.mem_map(SYSTEM, 0x1_0000, Prot::READ)
            .map_err(uc_err("system memory"))?;
        uc.mem_write(VREFINT_CAL_ADDR, &VREFINT_CAL.to_le_bytes())
            .map_err(uc_err("vrefint cal"))?;
        for (base, size) in [(PERIPH, PERIPH_SIZE), (AHB2, AHB2_SIZE), (PPB, PPB_SIZE)] {
            uc.mmio_map(
                base,
                size,
                Some(move |uc: &mut Unicorn<'_, Hw>, off: u64, sz: usize| {
                    periph_read(uc.get_data_mut(), (base + off) as u32, sz)
                }),
                Some(move |uc: &mut Unicorn<'_, Hw>, off: u64, sz: usize, v: u64| {
                    periph_write(uc.get_data_mut(), (base + off) as u32, sz, v)
                }),
            )
            .map_err(uc_err("mmio"))?;
        }
        uc.mmio_map(
            BITBAND,
            BITBAND_SIZE,
            Some(|uc: &mut Unicorn<'_, Hw>, off: u64, _sz: usize| {
                bitband_read(uc.get_data_mut(), (BITBAND + off) as u32)
            }),
            Some(|uc: &mut Unicorn<'_, Hw>, off: u64, _sz: usize, v: u64| {
                bitband_write(uc.get_data_mut(), (BITBAND + off) as u32, v)
            }),
        )
        .map_err(uc_err("bit-band mmio"))?;
        // Time: the instructions of each translation block as it starts
        // (decoded once per block: 32-bit Thumb-2 encodings start with
        // 0b11101, 0b11110 or 0b11111). Slices end and interrupts are
        // taken at block boundaries.
        uc.add_block_hook(1, 0, |uc, addr, size| {
            let hw = uc.get_data_mut();
            let n = match hw.block_instructions.get(&(addr as u32)) {
                Some(&n) => n,
                None => {
                    let n = count_instructions(&hw.code, addr as u32, size);
                    hw.block_instructions.insert(addr as u32, n);
                    n
                }
            };
            hw.periph.cycles += u64::from(n);
            if let Some(&exc) = hw.nvic.active.last() {
                if let Some(c) = hw.handler_instructions.get_mut(exc as usize) {
                    *c += u64::from(n);
                }
            }
            if let Some(p) = hw.profile.as_mut() {
                *p.entry(addr as u32).or_insert(0) += u64::from(n);
            }
            if hw.stop_now || hw.periph.cycles >= hw.stop_at {
                let _ = uc.emu_stop();
            }
        })
        .map_err(uc_err("block hook"))?;
        let wfi: Vec<u64> = uc.get_data().wfi.clone();
        for a in wfi {
            uc.add_code_hook(a, a, |uc, _addr, _size| {
                uc.get_data_mut().sleeping = true;
                let _ = uc.emu_stop();
            })
            .map_err(uc_err("wfi hook"))?;
        }
        uc.add_intr_hook(|uc, intno| {
            let pc = uc.reg_read(RegisterARM::PC).unwrap_or(0) as u32;
            let hw = uc.get_data_mut();
            if intno == EXCP_EXCEPTION_EXIT {
                hw.exc_return = Some(pc | 1);
            } else {
                hw.fault = true;
            }
            let _ = uc.emu_stop();
        })
        .map_err(uc_err("interrupt hook"))?;
        let mut board = Self {
            uc,
            image,
            instructions: 0,
            exceptions: [0; 16 + IRQS],
            resets: (0, 0),
            spare: Some(Box::new(Peripherals::new())),
            inject: None,
            outputs_at_reset: None,
            rtt,
        };
        board.power_on(false, false)?;
        Ok(board)
    }

    fn power_on(&mut self, watchdog: bool, software: bool) -> Result<(), BoardError> {
        for (base, bytes) in &self.image {
            self.uc.mem_write(*base, bytes).map_err(uc_err("image"))?;
            if (FLASH..FLASH + FLASH_SIZE).contains(base) {
                self.uc
                    .mem_write(base - FLASH, bytes)
                    .map_err(uc_err("boot alias"))?;
            }
        }
        let hw = self.uc.get_data_mut();
        if watchdog || software {
            hw.periph.reset(false, watchdog, software);
        }
        hw.nvic = Nvic::default();
        hw.sleeping = false;
        hw.exc_return = None;
        hw.reset_request = false;
        hw.fault = false;
        let sp = self.read_u32(FLASH as u32);
        let reset = self.read_u32(FLASH as u32 + 4);
        self.uc
            .reg_write(RegisterARM::MSP, u64::from(sp))
            .map_err(uc_err("msp"))?;
        self.uc
            .reg_write(RegisterARM::SP, u64::from(sp))
            .map_err(uc_err("sp"))?;
        self.uc
            .reg_write(RegisterARM::CONTROL, 0)
            .map_err(uc_err("control"))?;
        self.uc
            .reg_write(RegisterARM::PRIMASK, 0)
            .map_err(uc_err("primask"))?;
        self.uc
            .reg_write(RegisterARM::BASEPRI, 0)
            .map_err(uc_err("basepri"))?;
        self.uc.reg_write(RegisterARM::IPSR, 0).map_err(uc_err("ipsr"))?;
        self.uc
            .reg_write(RegisterARM::PC, u64::from(reset & !1))
            .map_err(uc_err("pc"))?;
        Ok(())
    }

    fn read_u32(&self, a: u32) -> u32 {
        let mut b = [0u8; 4];
        let _ = self.uc.mem_read(u64::from(a), &mut b);
        u32::from_le_bytes(b)
    }

    fn write_u32(&mut self, a: u32, v: u32) {
        let _ = self.uc.mem_write(u64::from(a), &v.to_le_bytes());
    }

    fn reg(&self, r: RegisterARM) -> u32 {
        self.uc.reg_read(r).unwrap_or(0) as u32
    }

    fn set(&mut self, r: RegisterARM, v: u32) {
        let _ = self.uc.reg_write(r, u64::from(v));
    }

    /// Instructions executed inside exception `exc`'s handler (innermost),
    /// since power-on.
    pub fn handler_instructions(&self, exc: u32) -> u64 {
        self.uc
            .get_data()
            .handler_instructions
            .get(exc as usize)
            .copied()
            .unwrap_or(0)
    }

    /// Instructions of the control ticks (TIM7's handler) and the ticks
    /// taken, since power-on.
    pub fn tick_instructions(&self) -> (u64, u64) {
        let tim7 = 16 + crate::regs::irq(crate::regs::pac::Interrupt::TIM7);
        (self.handler_instructions(tim7), self.exceptions[tim7 as usize])
    }

    /// The hottest blocks (address, instructions) when `VBOARD_PROFILE` is set.
    pub fn hot_blocks(&self, n: usize) -> Vec<(u32, u64)> {
        let mut v: Vec<(u32, u64)> = self
            .uc
            .get_data()
            .profile
            .iter()
            .flatten()
            .map(|(&a, &c)| (a, c))
            .collect();
        v.sort_by_key(|&(_, n)| std::cmp::Reverse(n));
        v.truncate(n);
        v
    }

    /// The peripherals (inputs, outputs, UART bytes).
    pub fn periph(&mut self) -> &mut Peripherals {
        &mut self.uc.get_data_mut().periph
    }

    /// Holds or releases the timer clocks ([`Peripherals::set_hold`]).
    pub fn set_hold(&mut self, on: bool) {
        self.periph().set_hold(on);
    }

    /// True when nothing can happen before the next timer event: the core
    /// asleep in `WFI` with nothing pending to take, no host byte arriving
    /// on USART2 RX and no transfer on its TX.
    pub fn quiet(&mut self) -> bool {
        let asleep = self.uc.get_data().sleeping && self.preempting().is_none();
        let p = self.periph();
        asleep && !p.rx_busy() && !p.tx_busy()
    }

    /// A word of the board's memory (0 where nothing is mapped), as a
    /// debug probe reads it.
    pub fn peek(&self, addr: u32) -> u32 {
        self.read_u32(addr)
    }

    /// Writes a word of the board's memory, as a debug probe does.
    pub fn poke(&mut self, addr: u32, v: u32) {
        self.write_u32(addr, v);
    }

    /// `len` bytes of the board's memory from `addr` (zeros where nothing
    /// is mapped).
    pub fn peek_bytes(&self, addr: u32, len: usize) -> Vec<u8> {
        let mut b = vec![0u8; len];
        let _ = self.uc.mem_read(u64::from(addr), &mut b);
        b
    }

    /// Core cycles since power-on.
    pub fn cycles(&self) -> u64 {
        self.uc.get_data().periph.cycles
    }

    /// Exception priority of exception number `exc` (lower is more urgent).
    fn priority(&self, exc: u32) -> i32 {
        match exc {
            HARD_FAULT => -1,
            SYSTICK => i32::from(self.uc.get_data().periph.systick_priority()),
            e if e >= 16 => i32::from(self.uc.get_data().nvic.priority[(e - 16) as usize]),
            _ => 0,
        }
    }

    /// The priority the core executes at (active exceptions, BASEPRI,
    /// PRIMASK).
    fn execution_priority(&self) -> i32 {
        let mut p = 256;
        for &a in &self.uc.get_data().nvic.active {
            p = p.min(self.priority(a));
        }
        let basepri = self.reg(RegisterARM::BASEPRI) & 0xF0;
        if basepri != 0 {
            p = p.min(basepri as i32);
        }
        if self.reg(RegisterARM::PRIMASK) & 1 != 0 {
            p = p.min(0);
        }
        p
    }

    /// The pending exception that preempts now, if any (lowest priority
    /// value, then lowest number).
    fn preempting(&self) -> Option<u32> {
        let hw = self.uc.get_data();
        if hw.nvic.hard_fault_pending {
            return Some(HARD_FAULT);
        }
        let current = self.execution_priority();
        let systick = hw.nvic.systick_pending.then(|| (self.priority(SYSTICK), SYSTICK));
        (0..IRQS)
            .filter(|&i| hw.nvic.pending[i] && hw.nvic.enabled[i])
            .map(|i| (self.priority(16 + i as u32), 16 + i as u32))
            .chain(systick)
            .filter(|&(p, _)| p < current)
            .min()
            .map(|(_, e)| e)
    }

    /// Exception entry (ARMv7-M ARM B1.5.6): the basic or extended (FP)
    /// frame on the main stack, LR = EXC_RETURN, IPSR, the vector.
    fn enter(&mut self, exc: u32, return_pc: u32) {
        let control = self.reg(RegisterARM::CONTROL);
        let fp = control & 0b100 != 0;
        let words: u32 = if fp { 26 } else { 8 };
        let sp0 = self.reg(RegisterARM::SP);
        let mut sp = sp0 - 4 * words;
        let realign = sp & 4 != 0;
        if realign {
            sp -= 4;
        }
        let xpsr = (self.reg(RegisterARM::XPSR) & !0x1FF & !(1 << 9))
            | (1 << 24)
            | (u32::from(realign) << 9)
            | (self.reg(RegisterARM::IPSR) & 0x1FF);
        let regs = [
            self.reg(RegisterARM::R0),
            self.reg(RegisterARM::R1),
            self.reg(RegisterARM::R2),
            self.reg(RegisterARM::R3),
            self.reg(RegisterARM::R12),
            self.reg(RegisterARM::LR),
            return_pc & !1,
            xpsr,
        ];
        for (k, v) in regs.iter().enumerate() {
            self.write_u32(sp + 4 * k as u32, *v);
        }
        if fp {
            let s = FP_CALLER_SAVED;
            for (k, r) in s.iter().enumerate() {
                let v = self.reg(*r);
                self.write_u32(sp + 32 + 4 * k as u32, v);
            }
            let fpscr = self.reg(RegisterARM::FPSCR);
            self.write_u32(sp + 32 + 64, fpscr);
        }
        let handler_mode = !self.uc.get_data().nvic.active.is_empty();
        let exc_return = match (handler_mode, fp) {
            (false, true) => 0xFFFF_FFE9,
            (false, false) => 0xFFFF_FFF9,
            (true, true) => 0xFFFF_FFE1,
            (true, false) => 0xFFFF_FFF1,
        };
        self.set(RegisterARM::SP, sp);
        self.set(RegisterARM::LR, exc_return);
        self.set(RegisterARM::CONTROL, control & !0b100);
        self.set(RegisterARM::IPSR, exc);
        let vtor = self.uc.get_data().nvic.vtor;
        let vector = self.read_u32(vtor + 4 * exc);
        let hw = self.uc.get_data_mut();
        if exc >= 16 {
            hw.nvic.pending[(exc - 16) as usize] = false;
        }
        if exc == HARD_FAULT {
            hw.nvic.hard_fault_pending = false;
        }
        if exc == SYSTICK {
            hw.nvic.systick_pending = false;
        }
        hw.nvic.active.push(exc);
        self.exceptions[exc as usize] += 1;
        self.set(RegisterARM::PC, vector & !1);
    }

    /// Exception return: the frame off the stack, the active exception
    /// retired.
    fn leave(&mut self, exc_return: u32) {
        let fp = exc_return & 0b1_0000 == 0;
        let sp = self.reg(RegisterARM::SP);
        let r = |k: u32| sp + 4 * k;
        let vals: Vec<u32> = (0..8).map(|k| self.read_u32(r(k))).collect();
        for (reg, v) in [
            RegisterARM::R0,
            RegisterARM::R1,
            RegisterARM::R2,
            RegisterARM::R3,
            RegisterARM::R12,
            RegisterARM::LR,
        ]
        .into_iter()
        .zip(&vals)
        {
            self.set(reg, *v);
        }
        let mut words = 8;
        if fp {
            let s = FP_CALLER_SAVED;
            for (k, reg) in s.iter().enumerate() {
                let v = self.read_u32(sp + 32 + 4 * k as u32);
                self.set(*reg, v);
            }
            let fpscr = self.read_u32(sp + 96);
            self.set(RegisterARM::FPSCR, fpscr);
            words = 26;
        }
        let xpsr = vals[7];
        let mut new_sp = sp + 4 * words;
        if xpsr & (1 << 9) != 0 {
            new_sp += 4;
        }
        self.set(RegisterARM::SP, new_sp);
        let control = self.reg(RegisterARM::CONTROL);
        self.set(
            RegisterARM::CONTROL,
            if fp { control | 0b100 } else { control & !0b100 },
        );
        self.uc.get_data_mut().nvic.active.pop();
        self.set(RegisterARM::XPSR, xpsr & !(1 << 9));
        self.set(RegisterARM::IPSR, xpsr & 0x1FF);
        self.set(RegisterARM::PC, vals[6] & !1);
    }

    fn raise(&mut self, ev: Events) {
        let hw = self.uc.get_data_mut();
        hw.nvic.systick_pending |= ev.systick;
        for i in ev.irqs {
            if let Some(p) = hw.nvic.pending.get_mut(i as usize) {
                *p = true;
            }
        }
    }

    /// The defmt frames the image logged since the last call: what is in
    /// RTT up-buffer 0 (`_SEGGER_RTT`), consumed as a debug probe would.
    /// Decode them with `defmt-print -e ELF`.
    pub fn take_defmt(&mut self) -> Vec<u8> {
        let Some(cb) = self.rtt else { return Vec::new() };
        // SEGGER RTT control block: id[16], max up, max down, then up
        // buffer 0: name, buffer, size, write offset, read offset, flags.
        let up = cb + 24;
        let (buf, size, write, read) = (
            self.read_u32(up + 4),
            self.read_u32(up + 8),
            self.read_u32(up + 12),
            self.read_u32(up + 16),
        );
        if size == 0 || write >= size || read >= size || write == read {
            return Vec::new();
        }
        let mut out = Vec::new();
        let mut r = read;
        while r != write {
            let end = if write > r { write } else { size };
            let mut chunk = vec![0u8; (end - r) as usize];
            let _ = self.uc.mem_read(u64::from(buf + r), &mut chunk);
            out.extend_from_slice(&chunk);
            r = if end == size { 0 } else { end };
        }
        self.write_u32(up + 16, write);
        out
    }

    /// Queues bytes from the host on USART2 RX.
    pub fn send(&mut self, bytes: &[u8]) {
        self.periph().receive(bytes);
    }

    /// Bytes the board sent on USART2 since the last call.
    pub fn take_sent(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.periph().tx_out)
    }

    /// Runs until core cycle `until` (virtual time `until / 168 MHz`).
    pub fn run_until(&mut self, until: u64) -> Result<(), Stop> {
        while self.cycles() < until {
            if let Some(exc) = self.preempting() {
                let pc = self.reg(RegisterARM::PC);
                let resume = if self.uc.get_data().sleeping { pc + 2 } else { pc };
                self.uc.get_data_mut().sleeping = false;
                self.enter(exc, resume);
                if exc == 16 + crate::regs::irq(crate::regs::pac::Interrupt::TIM7) {
                    match self.inject.take() {
                        Some(Injection::Hang) => self.set(RegisterARM::PC, HANG_AT as u32),
                        Some(Injection::Fault) => self.set(RegisterARM::PC, FAULT_AT as u32),
                        None => {}
                    }
                }
                continue;
            }
            let next = self
                .uc
                .get_data()
                .periph
                .next_event()
                .unwrap_or(u64::MAX)
                .min(until);
            if self.uc.get_data().sleeping {
                // WFI: asleep until the next event.
                self.advance_to(next.max(self.cycles()));
                if self.preempting().is_none() && self.cycles() >= until {
                    break;
                }
                continue;
            }
            let start = self.cycles();
            {
                let hw = self.uc.get_data_mut();
                hw.stop_at = next.max(start + 1);
                hw.stop_now = false;
            }
            let pc = self.reg(RegisterARM::PC);
            let result = self.uc.emu_start(u64::from(pc | 1), u64::MAX, 0, 0);
            self.instructions += self.cycles() - start;
            let now = self.cycles();
            self.advance_to(now);
            let hw = self.uc.get_data_mut();
            if let Some(ret) = hw.exc_return.take() {
                self.leave(ret);
                continue;
            }
            let pc = self.reg(RegisterARM::PC);
            if pc >= 0xFFFF_FF00 {
                self.leave(pc | 1);
                continue;
            }
            if self.uc.get_data().reset_request {
                self.trace(format_args!("software reset (AIRCR.SYSRESETREQ)"));
                self.resets.1 += 1;
                self.outputs_at_reset = Some(self.periph().outputs());
                let _ = self.power_on(false, true);
                continue;
            }
            let faulted = std::mem::take(&mut self.uc.get_data_mut().fault);
            if result.is_err() || faulted {
                self.trace(format_args!("fault {result:?}"));
                if self.uc.get_data().nvic.active.contains(&HARD_FAULT) {
                    return Err(Stop::Lockup { pc });
                }
                self.uc.get_data_mut().nvic.hard_fault_pending = true;
            }
        }
        Ok(())
    }

    /// A line on stderr when `VBOARD_TRACE` is set.
    fn trace(&self, what: fmt::Arguments<'_>) {
        if std::env::var_os("VBOARD_TRACE").is_some() {
            eprintln!(
                "vboard: cycle {} pc {:#x} lr {:#x} r0 {:#x} r1 {:#x} active {:?}: {what}",
                self.cycles(),
                self.reg(RegisterARM::PC),
                self.reg(RegisterARM::LR),
                self.reg(RegisterARM::R0),
                self.reg(RegisterARM::R1),
                self.uc.get_data().nvic.active
            );
        }
    }

    fn advance_to(&mut self, to: u64) {
        let Some(spare) = self.spare.take() else { return };
        let mut periph = std::mem::replace(&mut self.uc.get_data_mut().periph, spare);
        let ev = periph.advance(to, &mut UcMem(&mut self.uc));
        let watchdog = ev.watchdog_reset;
        self.spare = Some(std::mem::replace(&mut self.uc.get_data_mut().periph, periph));
        self.raise(ev);
        if watchdog {
            self.trace(format_args!("IWDG reset"));
            self.resets.0 += 1;
            self.outputs_at_reset = Some(self.periph().outputs());
            let _ = self.power_on(true, false);
        }
    }
}
