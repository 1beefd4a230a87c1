//! Register models of the peripherals the firmware touches (RM0090
//! sections in `docs/virtual-board.md`). Registers without a behaviour are
//! plain storage starting at their SVD reset value; the behaviours below
//! (ready bits, flags, counters, DMA transfers) are computed from the core
//! cycle count.

use std::collections::{HashMap, VecDeque};

use crate::regs::{irq, pac};
use crate::{addr, bits, rbits};

/// Core clock, Hz (HCLK after the firmware's clock setup).
pub const CORE_HZ: u64 = 168_000_000;
/// Core cycles per APB1 timer clock (84 MHz: TIM2/3/5/7).
const APB1_TIMER_CYCLES: u64 = 2;
/// Core cycles per UART character at 115 200 Bd, 8N1 (10 bits).
pub const UART_CHAR_CYCLES: u64 = CORE_HZ * 10 / 115_200;
/// Core cycles per LSI period / IWDG prescaler 4 (32 kHz LSI).
const LSI_CYCLES: u64 = CORE_HZ / 32_000;

/// What the board's inputs read: the plant's sensors and the switches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Inputs {
    /// Encoder counts of the three legs (TIM2, TIM3, TIM8).
    pub encoder_counts: [i32; 3],
    /// Raw 12-bit ADC counts of the force channels IN11, IN12, IN14.
    pub force_adc: [u16; 3],
    /// The break input PB12 held active (low): driver fault or E-stop.
    pub break_active: bool,
    /// The user button PA0 pressed.
    pub button: bool,
}

impl Default for Inputs {
    fn default() -> Self {
        Self {
            encoder_counts: [0; 3],
            force_adc: [2048; 3],
            break_active: false,
            button: false,
        }
    }
}

/// What the board drives: TIM1's outputs and the driver enable, as read
/// from the registers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Outputs {
    /// Compare value of each leg's channel (TIM1 CH4, CH2, CH3), 0 when the
    /// channel is forced inactive or MOE is off.
    pub compare: [u16; 3],
    /// TIM1 auto-reload (the compare's full scale).
    pub top: u16,
    /// Direction pin of each leg (PE8, PE10, PE12) high.
    pub dir_high: [bool; 3],
    /// TIM1 main output enable (BDTR.MOE).
    pub moe: bool,
    /// Driver enable PE15 high.
    pub drivers_enabled: bool,
}

/// Register addresses (from the PAC).
#[derive(Debug, Clone)]
pub struct Map {
    rcc_cr: u32,
    rcc_cfgr: u32,
    rcc_csr: u32,
    rcc_apb1rstr: u32,
    rcc_apb2rstr: u32,
    pwr_csr: u32,
    gpio_idr: [u32; 5],
    gpio_odr: [u32; 5],
    gpio_bsrr: [u32; 5],
    tim_sr: [u32; 6],
    tim_cnt: [u32; 6],
    tim_cr1: [u32; 6],
    tim_egr: [u32; 6],
    tim_psc: [u32; 6],
    tim_arr: [u32; 6],
    tim_smcr: [u32; 6],
    tim_dier: [u32; 6],
    tim_ccr1: [u32; 6],
    tim_ccr2: [u32; 6],
    tim1_rcr: u32,
    tim1_ccmr1: u32,
    tim1_ccmr2: u32,
    tim1_bdtr: u32,
    tim1_ccr: [u32; 4],
    iwdg_pr: u32,
    iwdg_rlr: u32,
    dma_isr: [u32; 2],
    dma_ifcr: [u32; 2],
    adc_sr: u32,
    adc_cr2: u32,
    adc_dr: u32,
    dma_base: [u32; 2],
    usart_sr: u32,
    usart_dr: u32,
    iwdg_kr: u32,
    iwdg_sr: u32,
    otg_grstctl: u32,
}

/// Timers with behaviours beyond their encoder counts, by their index in
/// the `tim_*` arrays (TIM1, TIM2, TIM3, TIM5, TIM7, TIM8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Tim {
    T1 = 0,
    T5 = 3,
    T7 = 4,
    T8 = 5,
}

impl Map {
    fn new() -> Self {
        macro_rules! tims {
            ($r:ident) => {
                [
                    addr!(TIM1, $r()),
                    addr!(TIM2, $r()),
                    addr!(TIM3, $r()),
                    addr!(TIM5, $r()),
                    addr!(TIM7, $r()),
                    addr!(TIM8, $r()),
                ]
            };
        }
        macro_rules! gpios {
            ($r:ident) => {
                [
                    addr!(GPIOA, $r()),
                    addr!(GPIOB, $r()),
                    addr!(GPIOC, $r()),
                    addr!(GPIOD, $r()),
                    addr!(GPIOE, $r()),
                ]
            };
        }
        Self {
            rcc_cr: addr!(RCC, cr()),
            rcc_cfgr: addr!(RCC, cfgr()),
            rcc_csr: addr!(RCC, csr()),
            rcc_apb1rstr: addr!(RCC, apb1rstr()),
            rcc_apb2rstr: addr!(RCC, apb2rstr()),
            pwr_csr: addr!(PWR, csr()),
            gpio_idr: gpios!(idr),
            gpio_odr: gpios!(odr),
            gpio_bsrr: gpios!(bsrr),
            tim_sr: tims!(sr),
            tim_cnt: tims!(cnt),
            tim_cr1: tims!(cr1),
            tim_egr: tims!(egr),
            tim_psc: tims!(psc),
            tim_arr: tims!(arr),
            tim_smcr: [
                addr!(TIM1, smcr()),
                addr!(TIM2, smcr()),
                addr!(TIM3, smcr()),
                addr!(TIM5, smcr()),
                0,
                addr!(TIM8, smcr()),
            ],
            tim_dier: tims!(dier),
            tim_ccr1: [
                addr!(TIM1, ccr(0)),
                addr!(TIM2, ccr(0)),
                addr!(TIM3, ccr(0)),
                addr!(TIM5, ccr(0)),
                0,
                addr!(TIM8, ccr(0)),
            ],
            tim_ccr2: [
                addr!(TIM1, ccr(1)),
                addr!(TIM2, ccr(1)),
                addr!(TIM3, ccr(1)),
                addr!(TIM5, ccr(1)),
                0,
                addr!(TIM8, ccr(1)),
            ],
            tim1_rcr: addr!(TIM1, rcr()),
            tim1_ccmr1: addr!(TIM1, ccmr1_output()),
            tim1_ccmr2: addr!(TIM1, ccmr2_output()),
            tim1_bdtr: addr!(TIM1, bdtr()),
            tim1_ccr: [
                addr!(TIM1, ccr(0)),
                addr!(TIM1, ccr(1)),
                addr!(TIM1, ccr(2)),
                addr!(TIM1, ccr(3)),
            ],
            iwdg_pr: addr!(IWDG, pr()),
            iwdg_rlr: addr!(IWDG, rlr()),
            dma_isr: [addr!(DMA1, lisr()), addr!(DMA1, hisr())],
            dma_ifcr: [addr!(DMA1, lifcr()), addr!(DMA1, hifcr())],
            adc_sr: addr!(ADC1, sr()),
            adc_cr2: addr!(ADC1, cr2()),
            adc_dr: addr!(ADC1, dr()),
            dma_base: [pac::DMA1::PTR as u32, pac::DMA2::PTR as u32],
            usart_sr: addr!(USART2, sr()),
            usart_dr: addr!(USART2, dr()),
            iwdg_kr: addr!(IWDG, kr()),
            iwdg_sr: addr!(IWDG, sr()),
            otg_grstctl: addr!(OTG_FS_GLOBAL, grstctl()),
        }
    }
}

/// Field masks (from the PAC).
#[derive(Debug, Clone)]
struct Fields {
    hsion: u32,
    hsirdy: u32,
    hseon: u32,
    hserdy: u32,
    pllon: u32,
    pllrdy: u32,
    plli2son: u32,
    plli2srdy: u32,
    sw: u32,
    sws_shift: u32,
    rmvf: u32,
    wdgrstf: u32,
    sftrstf: u32,
    porrstf: u32,
    pinrstf: u32,
    vosrdy: u32,
    uif: u32,
    cc1if: u32,
    cc2if: u32,
    bif: u32,
    uie: u32,
    cc1ie: u32,
    cc2ie: u32,
    cen: u32,
    ug: u32,
    moe: u32,
    sms: u32,
    bke: u32,
    oc1m: u32,
    oc2m: u32,
    adc_eoc: u32,
    adc_swstart: u32,
    adc_adon: u32,
    adc_dma: u32,
    adc_exten: u32,
    dma_en: u32,
    dma_circ: u32,
    dma_tcie: u32,
    dma_htie: u32,
    dma_teie: u32,
    usart_idle: u32,
    usart_txe: u32,
    usart_tc: u32,
    usart_idleie: u32,
    csrst: u32,
    ahbidl: u32,
}

impl Fields {
    fn new() -> Self {
        Self {
            hsion: bits!(RCC, |b| b.cr(), |w| w.hsion().set_bit()),
            hsirdy: rbits!(RCC, |b| b.cr(), |r| r.hsirdy().bit_is_set()),
            hseon: bits!(RCC, |b| b.cr(), |w| w.hseon().set_bit()),
            hserdy: rbits!(RCC, |b| b.cr(), |r| r.hserdy().bit_is_set()),
            pllon: bits!(RCC, |b| b.cr(), |w| w.pllon().set_bit()),
            pllrdy: rbits!(RCC, |b| b.cr(), |r| r.pllrdy().bit_is_set()),
            plli2son: bits!(RCC, |b| b.cr(), |w| w.plli2son().set_bit()),
            plli2srdy: rbits!(RCC, |b| b.cr(), |r| r.plli2srdy().bit_is_set()),
            sw: bits!(RCC, |b| b.cfgr(), |w| unsafe { w.sw().bits(0b11) }),
            sws_shift: bits!(RCC, |b| b.cfgr(), |w| unsafe { w.sws().bits(1) }).trailing_zeros(),
            rmvf: bits!(RCC, |b| b.csr(), |w| w.rmvf().set_bit()),
            wdgrstf: bits!(RCC, |b| b.csr(), |w| w.wdgrstf().set_bit()),
            sftrstf: bits!(RCC, |b| b.csr(), |w| w.sftrstf().set_bit()),
            porrstf: bits!(RCC, |b| b.csr(), |w| w.porrstf().set_bit()),
            pinrstf: bits!(RCC, |b| b.csr(), |w| w.padrstf().set_bit()),
            vosrdy: 1 << 14, // PWR_CSR.VOSRDY: not in the SVD (RM0090 §5.4.2)
            uif: rbits!(TIM1, |b| b.sr(), |r| r.uif().bit_is_set()),
            cc1if: rbits!(TIM1, |b| b.sr(), |r| r.cc1if().bit_is_set()),
            cc2if: rbits!(TIM1, |b| b.sr(), |r| r.cc2if().bit_is_set()),
            bif: rbits!(TIM1, |b| b.sr(), |r| r.bif().bit_is_set()),
            uie: bits!(TIM5, |b| b.dier(), |w| w.uie().set_bit()),
            cc1ie: bits!(TIM5, |b| b.dier(), |w| w.cc1ie().set_bit()),
            cc2ie: bits!(TIM5, |b| b.dier(), |w| w.cc2ie().set_bit()),
            cen: bits!(TIM1, |b| b.cr1(), |w| w.cen().set_bit()),
            ug: bits!(TIM1, |b| b.egr(), |w| w.ug().set_bit()),
            moe: bits!(TIM1, |b| b.bdtr(), |w| w.moe().set_bit()),
            sms: bits!(TIM2, |b| b.smcr(), |w| w.sms().set(0b111)),
            bke: bits!(TIM1, |b| b.bdtr(), |w| w.bke().set_bit()),
            oc1m: bits!(TIM1, |b| b.ccmr1_output(), |w| w.oc1m().set(0b111)),
            oc2m: bits!(TIM1, |b| b.ccmr1_output(), |w| w.oc2m().set(0b111)),
            adc_eoc: rbits!(ADC1, |b| b.sr(), |r| r.eoc().bit_is_set()),
            adc_swstart: bits!(ADC1, |b| b.cr2(), |w| w.swstart().set_bit()),
            adc_adon: bits!(ADC1, |b| b.cr2(), |w| w.adon().set_bit()),
            adc_dma: bits!(ADC1, |b| b.cr2(), |w| w.dma().set_bit()),
            adc_exten: bits!(ADC1, |b| b.cr2(), |w| w.exten().both_edges()),
            dma_en: bits!(DMA1, |b| b.st(0).cr(), |w| w.en().set_bit()),
            dma_circ: bits!(DMA1, |b| b.st(0).cr(), |w| w.circ().set_bit()),
            dma_tcie: bits!(DMA1, |b| b.st(0).cr(), |w| w.tcie().set_bit()),
            dma_htie: bits!(DMA1, |b| b.st(0).cr(), |w| w.htie().set_bit()),
            dma_teie: bits!(DMA1, |b| b.st(0).cr(), |w| w.teie().set_bit()),
            usart_idle: rbits!(USART2, |b| b.sr(), |r| r.idle().bit_is_set()),
            usart_txe: rbits!(USART2, |b| b.sr(), |r| r.txe().bit_is_set()),
            usart_tc: rbits!(USART2, |b| b.sr(), |r| r.tc().bit_is_set()),
            usart_idleie: bits!(USART2, |b| b.cr1(), |w| w.idleie().set_bit()),
            csrst: bits!(OTG_FS_GLOBAL, |b| b.grstctl(), |w| w.csrst().set_bit()),
            ahbidl: 1 << 31, // OTG_FS_GRSTCTL.AHBIDL: read-only, not writable in the SVD
        }
    }
}

/// DMA stream register offsets inside a controller, from the PAC.
#[derive(Debug, Clone, Copy)]
struct StreamRegs {
    cr: u32,
    ndtr: u32,
    par: u32,
    m0ar: u32,
}

fn stream_regs(n: usize) -> StreamRegs {
    let base = pac::DMA1::PTR as u32;
    StreamRegs {
        cr: addr!(DMA1, st(n).cr()) - base,
        ndtr: addr!(DMA1, st(n).ndtr()) - base,
        par: addr!(DMA1, st(n).par()) - base,
        m0ar: addr!(DMA1, st(n).m0ar()) - base,
    }
}

/// Flag bits of stream `n` in LISR/HISR (RM0090 §10.5.1: FEIF, DMEIF,
/// TEIF, HTIF, TCIF at 0, 2, 3, 4, 5 from the stream's shift).
const FLAG_SHIFT: [u32; 4] = [0, 6, 16, 22];
const TEIF: u32 = 1 << 3;
const HTIF: u32 = 1 << 4;
const TCIF: u32 = 1 << 5;

/// SysTick (PM0214 §4.5): control and status, reload, current value.
const SYST_CSR: u32 = 0xE000_E010;
const SYST_RVR: u32 = 0xE000_E014;
const SYST_CVR: u32 = 0xE000_E018;
/// SCB SHPR3: SysTick's priority in its top byte (PM0214 §4.4.8).
const SCB_SHPR3: u32 = 0xE000_ED20;
/// SYST_CSR ENABLE, TICKINT, CLKSOURCE (1: the core clock, 0: HCLK/8).
const SYST_ENABLE: u32 = 1;
const SYST_TICKINT: u32 = 1 << 1;
const SYST_CLKSOURCE: u32 = 1 << 2;

/// The interrupt and reset events of one step.
#[derive(Debug, Default)]
pub struct Events {
    /// IRQ lines raised (pending).
    pub irqs: Vec<u32>,
    /// SysTick counted down to 0 with its interrupt enabled.
    pub systick: bool,
    /// The IWDG expired: system reset.
    pub watchdog_reset: bool,
}

/// All peripheral state.
#[derive(Debug)]
pub struct Peripherals {
    map: Map,
    f: Fields,
    regs: HashMap<u32, u32>,
    resets: Vec<(u32, u32)>,
    /// Core cycles so far (the time base).
    pub cycles: u64,
    /// Core cycles up to which the peripherals were last advanced.
    advanced: u64,
    /// Core cycles the timer clocks (TIM1-8, the ADC's trigger, the IWDG)
    /// stood still while a lockstep host held them ([`Peripherals::set_hold`]).
    held: u64,
    /// The core cycle the current hold started at.
    hold_since: Option<u64>,
    /// Cycle each timer's counter was last (re)started and its count then.
    tim_origin: [(u64, u64); 6],
    /// Timer-clock cycle SysTick last (re)started counting from its reload.
    systick_origin: u64,
    /// TIM1 updates the firmware has seen (cleared UIF of).
    tim1_seen: u64,
    /// Items of the transfer each DMA stream was started with (DMA1 0-7, DMA2 8-15).
    dma_items: [u32; 16],
    /// Bytes from the host waiting to arrive on USART2 RX.
    pub rx_queue: VecDeque<u8>,
    /// Cycle the next RX byte completes (when bytes are queued).
    next_rx: Option<u64>,
    /// An idle line is due after the last RX byte.
    idle_due: Option<u64>,
    /// Bytes USART2 sent to the host.
    pub tx_out: Vec<u8>,
    /// Cycle the TX DMA moves its next byte.
    next_tx: Option<u64>,
    /// Next ADC scan (TIM1 CC1 event) cycle.
    next_scan: Option<u64>,
    /// IWDG: running, reload value, cycle of the last reload.
    iwdg: Option<(u64, u64)>,
    /// Board inputs.
    pub inputs: Inputs,
    /// The VDDA conversion of init (single software-started conversion).
    vref_raw: u16,
    /// ADC scans done.
    pub scans: u64,
}

/// VREFINT factory calibration (at 3.3 V) the system memory holds, and the
/// raw conversion the model returns for it (VDDA = 3.3 V).
pub const VREFINT_CAL: u16 = 1525;

impl Peripherals {
    /// The peripherals after a power-on reset.
    pub fn new() -> Self {
        let mut p = Self {
            map: Map::new(),
            f: Fields::new(),
            regs: HashMap::new(),
            resets: reset_values(),
            cycles: 0,
            advanced: 0,
            held: 0,
            hold_since: None,
            tim_origin: [(0, 0); 6],
            systick_origin: 0,
            tim1_seen: 0,
            dma_items: [0; 16],
            rx_queue: VecDeque::new(),
            next_rx: None,
            idle_due: None,
            tx_out: Vec::new(),
            next_tx: None,
            next_scan: None,
            iwdg: None,
            inputs: Inputs::default(),
            vref_raw: VREFINT_CAL,
            scans: 0,
        };
        p.reset(true, false, false);
        p
    }

    /// System reset: every register to its reset value, RCC_CSR's cause
    /// flags kept and the new one set.
    pub fn reset(&mut self, power_on: bool, watchdog: bool, software: bool) {
        let csr_flags = if power_on {
            0
        } else {
            self.read_raw(self.map.rcc_csr) & 0xFF00_0000
        };
        self.regs.clear();
        for &(a, v) in &self.resets {
            self.regs.insert(a, v);
        }
        let mut csr = self.read_raw(self.map.rcc_csr) & 0x00FF_FFFF | csr_flags | self.f.pinrstf;
        if power_on {
            csr |= self.f.porrstf;
        }
        if watchdog {
            csr |= self.f.wdgrstf;
        }
        if software {
            csr |= self.f.sftrstf;
        }
        self.regs.insert(self.map.rcc_csr, csr);
        self.tim_origin = [(self.tnow(), 0); 6];
        self.next_rx = None;
        self.idle_due = None;
        self.next_tx = None;
        self.next_scan = None;
        self.iwdg = None;
    }

    fn read_raw(&self, a: u32) -> u32 {
        self.regs.get(&a).copied().unwrap_or(0)
    }

    fn write_raw(&mut self, a: u32, v: u32) {
        self.regs.insert(a, v);
    }

    /// A peripheral register read (word address, the whole word).
    pub fn read(&mut self, a: u32) -> u32 {
        let m = &self.map;
        let f = &self.f;
        let v = self.read_raw(a);
        if a == m.rcc_cr {
            let mut r = v;
            for (on, rdy) in [
                (f.hsion, f.hsirdy),
                (f.hseon, f.hserdy),
                (f.pllon, f.pllrdy),
                (f.plli2son, f.plli2srdy),
            ] {
                r = if v & on != 0 { r | rdy } else { r & !rdy };
            }
            return r;
        }
        if a == m.rcc_cfgr {
            return (v & !(f.sw << f.sws_shift)) | ((v & f.sw) << f.sws_shift);
        }
        if a == m.pwr_csr {
            return v | f.vosrdy;
        }
        if let Some(port) = m.gpio_idr.iter().position(|&x| x == a) {
            return self.gpio_idr(port);
        }
        if let Some(t) = m.tim_cnt.iter().position(|&x| x == a) {
            return self.tim_count(t);
        }
        if let Some(t) = m.tim_sr.iter().position(|&x| x == a) {
            if t == Tim::T1 as usize {
                return self.tim1_sr();
            }
            return v;
        }
        if a == m.adc_dr {
            return u32::from(self.vref_raw);
        }
        if a == m.usart_sr {
            return v | f.usart_txe | f.usart_tc;
        }
        if a == m.usart_dr {
            // Reading DR after SR clears IDLE and the error flags.
            let sr = self.read_raw(m.usart_sr);
            self.write_raw(m.usart_sr, sr & !(f.usart_idle | 0xF));
            return 0;
        }
        if a == m.iwdg_sr {
            return 0;
        }
        if a == SYST_CVR {
            return self.systick_current();
        }
        if a == m.otg_grstctl {
            return (v & !f.csrst) | f.ahbidl;
        }
        v
    }

    /// A peripheral register write (word address, the whole word after
    /// merging a narrower store).
    pub fn write(&mut self, a: u32, v: u32, ev: &mut Events) {
        let m = self.map.clone();
        let f = self.f.clone();
        if a == m.rcc_csr {
            let cur = self.read_raw(a);
            let cleared = if v & f.rmvf != 0 { cur & 0x00FF_FFFF } else { cur };
            self.write_raw(a, (cleared & 0xFF00_0000) | (v & 0x00FF_FFFF & !f.rmvf));
            return;
        }
        if a == SYST_CSR {
            let was = self.read_raw(a);
            if v & SYST_ENABLE != 0 && was & SYST_ENABLE == 0 {
                self.systick_origin = self.tnow();
            }
            self.write_raw(a, v & (SYST_ENABLE | SYST_TICKINT | SYST_CLKSOURCE));
            return;
        }
        if a == SYST_CVR {
            // Any write clears the counter: it reloads at the next clock.
            self.systick_origin = self.tnow();
            return;
        }
        if a == m.rcc_apb1rstr || a == m.rcc_apb2rstr {
            // Peripheral resets: the registers of a reset timer start over.
            self.write_raw(a, v);
            return;
        }
        if let Some(port) = m.gpio_bsrr.iter().position(|&x| x == a) {
            let odr = self.read_raw(m.gpio_odr[port]);
            let set = v & 0xFFFF;
            let clear = v >> 16;
            self.write_raw(m.gpio_odr[port], (odr & !clear) | set);
            return;
        }
        if let Some(t) = m.tim_sr.iter().position(|&x| x == a) {
            // rc_w0: writing 0 clears, 1 leaves.
            let cur = if t == Tim::T1 as usize {
                self.tim1_sr()
            } else {
                self.read_raw(a)
            };
            self.write_raw(a, cur & v);
            if t == Tim::T1 as usize {
                self.tim1_seen = self.tim1_updates();
            }
            return;
        }
        if let Some(t) = m.tim_cr1.iter().position(|&x| x == a) {
            let was = self.read_raw(a) & f.cen != 0;
            let cnt = self.tim_count(t);
            self.write_raw(a, v);
            if v & f.cen != 0 && !was {
                self.tim_origin[t] = (self.tnow(), u64::from(cnt));
            }
            self.reschedule_scans();
            return;
        }
        if let Some(t) = m.tim_egr.iter().position(|&x| x == a) {
            if v & f.ug != 0 {
                // Update generation: counter to 0, UIF set.
                self.tim_origin[t] = (self.tnow(), 0);
                let sr = m.tim_sr[t];
                let cur = self.read_raw(sr);
                self.write_raw(sr, cur | f.uif);
            }
            return;
        }
        if let Some(t) = m.tim_cnt.iter().position(|&x| x == a) {
            self.tim_origin[t] = (self.tnow(), u64::from(v));
            self.write_raw(a, v);
            return;
        }
        if a == m.adc_cr2 {
            self.write_raw(a, v & !f.adc_swstart);
            if v & f.adc_swstart != 0 && v & f.adc_adon != 0 {
                let sr = self.read_raw(m.adc_sr);
                self.write_raw(m.adc_sr, sr | f.adc_eoc);
            }
            self.reschedule_scans();
            return;
        }
        if a == m.usart_dr {
            // Direct (non-DMA) transmission: the byte goes out.
            self.tx_out.push(v as u8);
            return;
        }
        if a == m.iwdg_kr {
            match v & 0xFFFF {
                0xCCCC => self.iwdg = Some((self.tnow(), 0)),
                0xAAAA => {
                    let now = self.tnow();
                    if let Some(w) = self.iwdg.as_mut() {
                        w.0 = now;
                    }
                }
                _ => {}
            }
            self.write_raw(a, v);
            return;
        }
        if let Some((dma, off)) = self.dma_offset(a) {
            self.dma_write(dma, off, v, ev);
            return;
        }
        self.write_raw(a, v);
    }
}

impl Default for Peripherals {
    fn default() -> Self {
        Self::new()
    }
}

/// The registers whose SVD reset value is not zero, among those the
/// firmware touches.
fn reset_values() -> Vec<(u32, u32)> {
    use crate::regs::{addr as a, reset as r};
    macro_rules! rv {
        ($v:ident, $p:ident, $($reg:tt)+) => {
            $v.push((a(pac::$p::PTR, |b| b.$($reg)+), r(pac::$p::PTR, |b| b.$($reg)+)));
        };
    }
    let mut v = Vec::with_capacity(32);
    rv!(v, RCC, cr());
    rv!(v, RCC, pllcfgr());
    rv!(v, RCC, plli2scfgr());
    rv!(v, RCC, csr());
    rv!(v, RCC, ahb1enr());
    rv!(v, GPIOA, moder());
    rv!(v, GPIOA, ospeedr());
    rv!(v, GPIOA, pupdr());
    rv!(v, GPIOB, moder());
    rv!(v, GPIOB, ospeedr());
    rv!(v, GPIOB, pupdr());
    // The SVD gives TIMx_ARR a reset value of 0; RM0090 (§17.4.12,
    // §18.4.12, §20.4.8) and the silicon reset it to all ones, which the
    // HAL's TIM5 monotonic relies on (it never writes ARR).
    for (a, full) in [
        (addr!(TIM1, arr()), 0xFFFF),
        (addr!(TIM2, arr()), 0xFFFF_FFFF),
        (addr!(TIM3, arr()), 0xFFFF),
        (addr!(TIM5, arr()), 0xFFFF_FFFF),
        (addr!(TIM7, arr()), 0xFFFF),
        (addr!(TIM8, arr()), 0xFFFF),
    ] {
        v.push((a, full));
    }
    rv!(v, USART2, sr());
    rv!(v, IWDG, rlr());
    rv!(v, DBGMCU, idcode());
    rv!(v, OTG_FS_GLOBAL, grstctl());
    rv!(v, OTG_FS_GLOBAL, gintsts());
    rv!(v, OTG_FS_GLOBAL, gusbcfg());
    rv!(v, OTG_FS_GLOBAL, cid());
    v
}

impl Peripherals {
    fn gpio_idr(&self, port: usize) -> u32 {
        let odr = self.read_raw(self.map.gpio_odr[port]);
        let mut idr = odr & 0xFFFF;
        match port {
            // PA0: the user button (high = pressed).
            0 => idr = (idr & !1) | u32::from(self.inputs.button),
            // PB12: the break input, active low.
            1 => idr = (idr & !(1 << 12)) | (u32::from(!self.inputs.break_active) << 12),
            _ => {}
        }
        idr
    }

    fn is_encoder(&self, t: usize) -> bool {
        let smcr = self.map.tim_smcr[t];
        smcr != 0 && self.read_raw(smcr) & self.f.sms == 3
    }

    /// Timer clock ticks of timer `t` per core cycle divisor (PSC + 1
    /// included).
    fn tim_divisor(&self, t: usize) -> u64 {
        let psc = self.read_raw(self.map.tim_psc[t]) & 0xFFFF;
        let bus = if t == Tim::T1 as usize || t == Tim::T8 as usize {
            1
        } else {
            APB1_TIMER_CYCLES
        };
        bus * (u64::from(psc) + 1)
    }

    fn tim_arr(&self, t: usize) -> u64 {
        u64::from(self.read_raw(self.map.tim_arr[t]))
    }

    /// The counter as an unwrapped count since its origin.
    fn tim_unwrapped(&self, t: usize, at: u64) -> u64 {
        let (c0, n0) = self.tim_origin[t];
        if self.read_raw(self.map.tim_cr1[t]) & self.f.cen == 0 {
            return n0;
        }
        n0 + (at.saturating_sub(c0)) / self.tim_divisor(t)
    }

    fn tim_count(&self, t: usize) -> u32 {
        if self.is_encoder(t) {
            let leg = match t {
                1 => 0,
                2 => 1,
                _ => 2,
            };
            let arr = self.tim_arr(t);
            let c = self.inputs.encoder_counts[leg] as i64;
            return c.rem_euclid(arr as i64 + 1) as u32;
        }
        (self.tim_unwrapped(t, self.tnow()) % (self.tim_arr(t) + 1)) as u32
    }

    /// TIM1 updates since its start (centre-aligned: one per RCR + 1 half
    /// periods of ARR counts).
    fn tim1_updates(&self) -> u64 {
        let t = Tim::T1 as usize;
        let arr = self.tim_arr(t).max(1);
        let rcr = u64::from(self.read_raw(self.map.tim1_rcr) & 0xFF);
        self.tim_unwrapped(t, self.tnow()) / (arr * (rcr + 1))
    }

    fn tim1_sr(&self) -> u32 {
        let mut sr = self.read_raw(self.map.tim_sr[0]);
        if self.tim1_updates() > self.tim1_seen {
            sr |= self.f.uif;
        }
        sr
    }

    /// TIM1 outputs as the plant sees them.
    pub fn outputs(&self) -> Outputs {
        let m = &self.map;
        let ccmr1 = self.read_raw(m.tim1_ccmr1);
        let ccmr2 = self.read_raw(m.tim1_ccmr2);
        let moe = self.read_raw(m.tim1_bdtr) & self.f.moe != 0;
        // CCMR1 and CCMR2 share the layout (OC1M/OC3M low, OC2M/OC4M high).
        let field = |reg: u32, mask: u32| (reg & mask) >> mask.trailing_zeros();
        let mode = |ch: usize| -> u32 {
            match ch {
                1 => field(ccmr1, self.f.oc1m),
                2 => field(ccmr1, self.f.oc2m),
                3 => field(ccmr2, self.f.oc1m),
                _ => field(ccmr2, self.f.oc2m),
            }
        };
        let ccr = |ch: usize| self.read_raw(m.tim1_ccr[ch - 1]) as u16;
        let channels = [4usize, 2, 3];
        let compare = channels.map(|ch| if moe && mode(ch) == 0b110 { ccr(ch) } else { 0 });
        let odr_e = self.read_raw(self.map.gpio_odr[4]);
        Outputs {
            compare,
            top: self.tim_arr(0) as u16,
            dir_high: [8, 10, 12].map(|pin| odr_e & (1 << pin) != 0),
            moe,
            drivers_enabled: odr_e & (1 << 15) != 0,
        }
    }
}

/// Guest memory as the DMA controllers see it.
pub trait Memory {
    /// Reads a byte (0 where nothing is mapped).
    fn read_u8(&mut self, addr: u32) -> u8;
    /// Writes a half-word.
    fn write_u16(&mut self, addr: u32, v: u16);
    /// Writes a byte.
    fn write_u8(&mut self, addr: u32, v: u8);
}

/// The DMA streams the model moves, as (controller, stream).
const UART_RX: (usize, usize) = (0, 5);
const UART_TX: (usize, usize) = (0, 6);
const ADC_DMA: (usize, usize) = (1, 0);

impl Peripherals {
    fn dma_offset(&self, a: u32) -> Option<(usize, u32)> {
        self.map
            .dma_base
            .iter()
            .position(|&b| (b..b + 0x100).contains(&a))
            .map(|d| (d, a - self.map.dma_base[d]))
    }

    fn stream_addr(&self, (d, n): (usize, usize)) -> StreamRegs {
        let r = stream_regs(n);
        let b = self.map.dma_base[d];
        StreamRegs {
            cr: b + r.cr,
            ndtr: b + r.ndtr,
            par: b + r.par,
            m0ar: b + r.m0ar,
        }
    }

    fn stream_enabled(&self, s: (usize, usize)) -> bool {
        self.read_raw(self.stream_addr(s).cr) & self.f.dma_en != 0
    }

    fn stream_irq(s: (usize, usize)) -> Option<u32> {
        match s {
            UART_RX => Some(irq(pac::Interrupt::DMA1_STREAM5)),
            UART_TX => Some(irq(pac::Interrupt::DMA1_STREAM6)),
            ADC_DMA => Some(irq(pac::Interrupt::DMA2_STREAM0)),
            _ => None,
        }
    }

    fn set_flag(&mut self, s: (usize, usize), flag: u32, ev: &mut Events) {
        let (d, n) = s;
        let isr = self.map.dma_base[d] + (self.map.dma_isr[n / 4] - self.map.dma_base[0]);
        let cur = self.read_raw(isr);
        self.write_raw(isr, cur | (flag << FLAG_SHIFT[n % 4]));
        let cr = self.read_raw(self.stream_addr(s).cr);
        let enabled = match flag {
            TCIF => cr & self.f.dma_tcie != 0,
            HTIF => cr & self.f.dma_htie != 0,
            TEIF => cr & self.f.dma_teie != 0,
            _ => false,
        };
        if enabled {
            if let Some(i) = Self::stream_irq(s) {
                ev.irqs.push(i);
            }
        }
    }

    fn dma_write(&mut self, d: usize, off: u32, v: u32, _ev: &mut Events) {
        let base = self.map.dma_base[d];
        let a = base + off;
        let ifcr = [
            self.map.dma_ifcr[0] - self.map.dma_base[0],
            self.map.dma_ifcr[1] - self.map.dma_base[0],
        ];
        if let Some(half) = ifcr.iter().position(|&o| o == off) {
            let isr = base + (self.map.dma_isr[half] - self.map.dma_base[0]);
            let cur = self.read_raw(isr);
            self.write_raw(isr, cur & !v);
            return;
        }
        let stream = (0..8).find(|&n| stream_regs(n).cr == off);
        let was = self.read_raw(a) & self.f.dma_en != 0;
        self.write_raw(a, v);
        let Some(n) = stream else { return };
        let s = (d, n);
        let now = v & self.f.dma_en != 0;
        if now && !was {
            let items = self.read_raw(self.stream_addr(s).ndtr) & 0xFFFF;
            self.dma_items[d * 8 + n] = items;
            if s == UART_TX {
                // The whole chunk at once, when its last character has
                // left (its only interrupt is the transfer complete).
                self.next_tx = Some(self.cycles + u64::from(items.max(1)) * UART_CHAR_CYCLES);
            }
            if s == UART_RX && !self.rx_queue.is_empty() && self.next_rx.is_none() {
                self.next_rx = Some(self.cycles + UART_CHAR_CYCLES);
            }
            self.reschedule_scans();
        }
        if !now && s == UART_TX {
            self.next_tx = None;
        }
    }

    /// One item moved by stream `s` (NDTR down, half/complete flags,
    /// circular reload); returns the item's memory offset.
    fn dma_step(&mut self, s: (usize, usize), ev: &mut Events) -> Option<u32> {
        let r = self.stream_addr(s);
        let cr = self.read_raw(r.cr);
        if cr & self.f.dma_en == 0 {
            return None;
        }
        let total = self.dma_items[s.0 * 8 + s.1].max(1);
        let ndtr = self.read_raw(r.ndtr) & 0xFFFF;
        if ndtr == 0 {
            return None;
        }
        let index = total - ndtr;
        let left = ndtr - 1;
        if left == total / 2 {
            self.set_flag(s, HTIF, ev);
        }
        if left == 0 {
            self.set_flag(s, TCIF, ev);
            if cr & self.f.dma_circ != 0 {
                self.write_raw(r.ndtr, total);
            } else {
                self.write_raw(r.ndtr, 0);
                self.write_raw(r.cr, cr & !self.f.dma_en);
            }
        } else {
            self.write_raw(r.ndtr, left);
        }
        Some(index)
    }

    fn reschedule_scans(&mut self) {
        let cr2 = self.read_raw(self.map.adc_cr2);
        let triggered =
            cr2 & self.f.adc_adon != 0 && cr2 & self.f.adc_dma != 0 && cr2 & self.f.adc_exten != 0;
        let tim1_on = self.read_raw(self.map.tim_cr1[0]) & self.f.cen != 0;
        if triggered && tim1_on && self.stream_enabled(ADC_DMA) {
            if self.next_scan.is_none() {
                self.next_scan = Some(self.tnow() + self.pwm_period_cycles());
            }
        } else {
            self.next_scan = None;
        }
    }

    /// Longest delay of an ADC scan's DMA transfer behind its trigger,
    /// cycles: the time the scans take to fill the stream's buffer once
    /// (its items over the conversions of a scan, PWM periods: one tick of
    /// the image, 1 ms at 1 kHz, 125 µs at 8 kHz). The firmware reads the
    /// buffer once per tick (and its boot tare polls the transfer-complete
    /// flag once per buffer); every slice end moves the scans due by then,
    /// so a tick sees all of them and each buffer raises its flag.
    fn scan_batch_cycles(&self) -> u64 {
        let items = u64::from(self.dma_items[ADC_DMA.0 * 8 + ADC_DMA.1].max(1));
        let scans = (items / self.inputs.force_adc.len() as u64).max(1);
        scans * self.pwm_period_cycles()
    }

    /// The PWM period (centre-aligned: up and down, 2 × ARR counts).
    fn pwm_period_cycles(&self) -> u64 {
        2 * self.tim_arr(0).max(1) * self.tim_divisor(0)
    }

    /// True while host bytes are still arriving on USART2 RX or the idle
    /// line after them is not yet raised.
    pub fn rx_busy(&self) -> bool {
        !self.rx_queue.is_empty() || self.next_rx.is_some() || self.idle_due.is_some()
    }

    /// True while a USART2 TX transfer is under way.
    pub fn tx_busy(&self) -> bool {
        self.next_tx.is_some()
    }

    /// Queues bytes from the host on USART2 RX.
    pub fn receive(&mut self, bytes: &[u8]) {
        self.rx_queue.extend(bytes);
        if self.next_rx.is_none() && !self.rx_queue.is_empty() {
            self.next_rx = Some(self.cycles + UART_CHAR_CYCLES);
        }
    }

    /// Cycles of an IWDG timeout at its current prescaler and reload
    /// (RM0090 §21.3.3: LSI / 4·2^PR, RLR + 1 counts).
    fn iwdg_timeout(&self) -> u64 {
        let pr = (self.read_raw(self.map.iwdg_pr) & 7).min(6);
        let rlr = u64::from(self.read_raw(self.map.iwdg_rlr) & 0xFFF);
        (rlr + 1) * (4u64 << pr) * LSI_CYCLES
    }

    /// The next cycle at which a timer interrupt source of timer `t` fires.
    fn tim_next(&self, t: usize) -> Option<u64> {
        let cr1 = self.read_raw(self.map.tim_cr1[t]);
        if cr1 & self.f.cen == 0 {
            return None;
        }
        let dier = self.read_raw(self.map.tim_dier[t]);
        let period = self.tim_arr(t) + 1;
        let u = self.tim_unwrapped(t, self.tnow());
        let mut targets = Vec::new();
        if dier & self.f.uie != 0 {
            targets.push((u / period + 1) * period);
        }
        for (ie, ccr) in [
            (self.f.cc1ie, self.map.tim_ccr1[t]),
            (self.f.cc2ie, self.map.tim_ccr2[t]),
        ] {
            if dier & ie != 0 && ccr != 0 {
                let v = u64::from(self.read_raw(ccr)) % period;
                let mut k = (u / period) * period + v;
                if k <= u {
                    k += period;
                }
                targets.push(k);
            }
        }
        let (c0, n0) = self.tim_origin[t];
        let div = self.tim_divisor(t);
        targets.into_iter().min().map(|k| c0 + (k - n0) * div + self.held)
    }

    /// SysTick's period in timer-clock cycles when it counts with its
    /// interrupt enabled.
    fn systick_period(&self) -> Option<u64> {
        let csr = self.read_raw(SYST_CSR);
        if csr & (SYST_ENABLE | SYST_TICKINT) != SYST_ENABLE | SYST_TICKINT {
            return None;
        }
        let div = if csr & SYST_CLKSOURCE != 0 { 1 } else { 8 };
        Some((u64::from(self.read_raw(SYST_RVR) & 0x00FF_FFFF) + 1) * div)
    }

    /// SYST_CVR: counting down from the reload since the origin.
    fn systick_current(&self) -> u32 {
        let csr = self.read_raw(SYST_CSR);
        if csr & SYST_ENABLE == 0 {
            return 0;
        }
        let div = if csr & SYST_CLKSOURCE != 0 { 1 } else { 8 };
        let n = u64::from(self.read_raw(SYST_RVR) & 0x00FF_FFFF) + 1;
        let counted = (self.tnow().saturating_sub(self.systick_origin) / div) % n;
        (n - 1 - counted) as u32
    }

    /// SysTick's priority byte (SHPR3's top byte, 4 implemented bits).
    pub fn systick_priority(&self) -> u8 {
        ((self.read_raw(SCB_SHPR3) >> 24) as u8) & 0xF0
    }

    /// The next cycle anything happens on its own.
    pub fn next_event(&self) -> Option<u64> {
        let uart = [self.next_tx, self.next_rx, self.idle_due]
            .into_iter()
            .flatten()
            .min();
        if self.hold_since.is_some() {
            // The timer clocks stand still: only the UART's DMA moves.
            return uart;
        }
        // ADC scans raise no interrupt (the firmware polls the stream's
        // flags): they are moved in batches, at most a batch late.
        let scans = self
            .scan_due()
            .map(|c| c.max(self.cycles) + self.scan_batch_cycles());
        let mut next = uart.into_iter().chain(scans).min();
        for t in [Tim::T5 as usize, Tim::T7 as usize] {
            next = next.into_iter().chain(self.tim_next(t)).min();
        }
        if let Some(p) = self.systick_period() {
            let k = self.tnow().saturating_sub(self.systick_origin) / p + 1;
            next = next
                .into_iter()
                .chain([self.systick_origin + k * p + self.held])
                .min();
        }
        if let Some((last, _)) = self.iwdg {
            next = next
                .into_iter()
                .chain([last + self.iwdg_timeout() + self.held])
                .min();
        }
        next
    }

    /// The control period the image set on TIM7 (its tick), core cycles:
    /// (PSC + 1)(ARR + 1) timer clocks of the APB1 timer clock
    /// (RM0090 §20.3.2); `None` before TIM7 runs (CR1 CEN).
    pub fn tick_period_cycles(&self) -> Option<u64> {
        let t = Tim::T7 as usize;
        (self.read_raw(self.map.tim_cr1[t]) & self.f.cen != 0)
            .then(|| self.tim_divisor(t) * (self.tim_arr(t) + 1))
    }

    /// Where in its period TIM7 overflows (the tick starts), in the timer
    /// clocks' time modulo [`Peripherals::tick_period_cycles`]; `None`
    /// before TIM7 runs.
    pub fn tick_phase_cycles(&self) -> Option<u64> {
        let t = Tim::T7 as usize;
        let period = self.tick_period_cycles()?;
        let (c0, n0) = self.tim_origin[t];
        let origin = i128::from(c0) - i128::from(n0 * self.tim_divisor(t));
        Some(origin.rem_euclid(i128::from(period)) as u64)
    }

    /// The timer clocks' time, core cycles: those run less those held
    /// ([`Peripherals::set_hold`]).
    pub fn timer_cycles(&self) -> u64 {
        self.tnow()
    }

    /// The timer clocks' time: core cycles less those held, frozen while
    /// held.
    fn tnow(&self) -> u64 {
        self.hold_since.unwrap_or(self.cycles) - self.held
    }

    /// The core cycle of the next ADC scan (none while held).
    fn scan_due(&self) -> Option<u64> {
        match self.hold_since {
            Some(_) => None,
            None => self.next_scan.map(|s| s + self.held),
        }
    }

    /// Holds (`true`) or releases the timer clocks: TIM1-8 (the control
    /// tick, the monotonic, the PWM and its ADC trigger) and the IWDG stand
    /// still while the core, the UART and its DMA run on, as a lockstep
    /// host's commands are taken between two ticks (`crate::lockstep`).
    /// Call between runs (the peripherals advanced to the core's cycle).
    pub fn set_hold(&mut self, on: bool) {
        match (on, self.hold_since) {
            (true, None) => self.hold_since = Some(self.cycles),
            (false, Some(since)) => {
                self.held += self.cycles - since;
                self.hold_since = None;
            }
            _ => {}
        }
    }

    /// Timer flags of `t` raised in (from, to].
    fn tim_flags(&mut self, t: usize, from: u64, to: u64, ev: &mut Events) {
        if self.read_raw(self.map.tim_cr1[t]) & self.f.cen == 0 {
            return;
        }
        let period = self.tim_arr(t) + 1;
        let (u0, u1) = (self.tim_unwrapped(t, from), self.tim_unwrapped(t, to));
        if u1 == u0 {
            return;
        }
        let dier = self.read_raw(self.map.tim_dier[t]);
        let mut flags = 0;
        let mut fire = false;
        if u1 / period > u0 / period {
            flags |= self.f.uif;
            fire |= dier & self.f.uie != 0;
        }
        for (flag, ie, ccr) in [
            (self.f.cc1if, self.f.cc1ie, self.map.tim_ccr1[t]),
            (self.f.cc2if, self.f.cc2ie, self.map.tim_ccr2[t]),
        ] {
            if ccr == 0 {
                continue;
            }
            let v = u64::from(self.read_raw(ccr)) % period;
            // A k ≡ v (mod period) in (u0, u1].
            let first = (u0 / period) * period + v;
            let first = if first <= u0 { first + period } else { first };
            if first <= u1 {
                flags |= flag;
                fire |= dier & ie != 0;
            }
        }
        if flags != 0 {
            let sr = self.map.tim_sr[t];
            let cur = self.read_raw(sr);
            self.write_raw(sr, cur | flags);
            if fire {
                ev.irqs.push(if t == Tim::T5 as usize {
                    irq(pac::Interrupt::TIM5)
                } else {
                    irq(pac::Interrupt::TIM7)
                });
            }
        }
    }

    /// Advances the peripherals to cycle `to`, moving the DMA transfers due
    /// by then; returns the interrupts raised.
    pub fn advance(&mut self, to: u64, mem: &mut dyn Memory) -> Events {
        let mut ev = Events::default();
        let from = self.advanced.min(to);
        loop {
            let due = [self.next_tx, self.next_rx, self.idle_due, self.scan_due()]
                .into_iter()
                .flatten()
                .filter(|&c| c <= to)
                .min();
            let Some(at) = due else { break };
            self.cycles = at;
            if self.next_tx == Some(at) {
                self.next_tx = None;
                let r = self.stream_addr(UART_TX);
                let m0 = self.read_raw(r.m0ar);
                while let Some(i) = self.dma_step(UART_TX, &mut ev) {
                    self.tx_out.push(mem.read_u8(m0 + i));
                }
            }
            if self.next_rx == Some(at) {
                self.next_rx = None;
                if let Some(byte) = self.rx_queue.pop_front() {
                    let r = self.stream_addr(UART_RX);
                    let m0 = self.read_raw(r.m0ar);
                    if let Some(i) = self.dma_step(UART_RX, &mut ev) {
                        mem.write_u8(m0 + i, byte);
                    }
                    // A byte the DMA did not take is an overrun.
                    if self.rx_queue.is_empty() {
                        self.idle_due = Some(at + UART_CHAR_CYCLES);
                    } else {
                        self.next_rx = Some(at + UART_CHAR_CYCLES);
                    }
                }
            }
            if self.idle_due == Some(at) {
                self.idle_due = None;
                let sr = self.read_raw(self.map.usart_sr);
                self.write_raw(self.map.usart_sr, sr | self.f.usart_idle);
                let cr1 = self.read_raw(addr!(USART2, cr1()));
                if cr1 & self.f.usart_idleie != 0 {
                    ev.irqs.push(irq(pac::Interrupt::USART2));
                }
            }
            if self.scan_due() == Some(at) {
                self.next_scan = None;
                let r = self.stream_addr(ADC_DMA);
                let m0 = self.read_raw(r.m0ar);
                for v in self.inputs.force_adc {
                    if let Some(i) = self.dma_step(ADC_DMA, &mut ev) {
                        mem.write_u16(m0 + 2 * i, v);
                    }
                }
                self.scans += 1;
                self.reschedule_scans();
            }
        }
        self.cycles = to;
        self.advanced = to;
        if self.hold_since.is_some() {
            return ev;
        }
        for t in [Tim::T5 as usize, Tim::T7 as usize] {
            self.tim_flags(t, from - self.held, to - self.held, &mut ev);
        }
        if let Some(p) = self.systick_period() {
            let o = self.systick_origin;
            let (a, b) = (
                (from - self.held).saturating_sub(o) / p,
                (to - self.held).saturating_sub(o) / p,
            );
            ev.systick |= b > a;
        }
        // The break input: BIF set, MOE cleared by the hardware (RM0090
        // §17.3.12).
        let bdtr = self.read_raw(self.map.tim1_bdtr);
        if self.inputs.break_active && bdtr & self.f.bke != 0 {
            self.write_raw(self.map.tim1_bdtr, bdtr & !self.f.moe);
            let sr = self.read_raw(self.map.tim_sr[0]);
            self.write_raw(self.map.tim_sr[0], sr | self.f.bif);
        }
        if let Some((last, _)) = self.iwdg {
            if to >= last + self.iwdg_timeout() + self.held {
                ev.watchdog_reset = true;
            }
        }
        ev
    }
}
