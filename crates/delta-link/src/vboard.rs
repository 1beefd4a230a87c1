//! The `vboard` link: the unmodified release image of `firmware/stm32f407`
//! on the virtual board (`firmware/vboard`, `delta-vboard --serve`) with
//! `delta-sim`'s plant in the loop, as a separate process: its USART2 is
//! bridged to a loopback TCP socket and the host talks the board's own
//! protocol on it ([`Client`]). The board is free running (`HelloReply`
//! with `BoardId::Stm32f407`): the host streams ([`crate::Clocked::streaming`]).
//!
//! The virtual board links unicorn (GPL-2.0): it is only ever spawned,
//! never linked into this crate. Its binary is `DELTA_VBOARD` when set,
//! else built with `cargo build --release` in `firmware/vboard`; the image
//! is `DELTA_VBOARD_ELF` when set, else built with `cargo build --release`
//! in `firmware/stm32f407` (cargo decides what is stale; both builds
//! happen before any timed wait).
//!
//! Time: the board's time is virtual (one instruction = one cycle at
//! 168 MHz), its periods paced by the wall clock; with a host window
//! ([`VboardOptions::host_window_periods`], 1 by default) the board waits
//! once it has sent something the host has not answered (`delta-vboard
//! --host-window`, `firmware/vboard/src/serve.rs`), so a slow host cannot
//! make it run away (a real board never waits).

use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::board::{BoardInjection, BoardStep, OutputsAtReset};
use crate::client::{Client, ClientOptions, TickReply, Transport};
use crate::device::DeviceLink;
use crate::error::LinkError;
use crate::inject::{FaultInjector, Plan};
use crate::qemu::{cargo_build_release_with, collect, free_port};

/// The link's name.
pub const LINK: &str = "vboard";

/// Periods the virtual board's USART2 TX stays idle before it waits for a
/// host that has not answered, by default.
pub const DEFAULT_HOST_WINDOW_PERIODS: u64 = 1;

fn firmware_dir(board: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../firmware")
        .join(board)
}

/// Starts the virtual board `bin` on the image `elf` with `args`, its
/// stderr collected (for the errors).
fn spawn(bin: &Path, elf: &Path, args: &[String]) -> Result<(Child, Option<JoinHandle<String>>), LinkError> {
    let mut child = Process::new(bin)
        .arg(elf)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| open_err(format!("cannot start {}: {e}", bin.display())))?;
    let stderr = collect(child.stderr.take());
    Ok((child, stderr))
}

fn open_err(reason: String) -> LinkError {
    LinkError::Open {
        link: LINK.into(),
        reason,
    }
}

/// `var` when set (it must name a file), else `built` after
/// `cargo build --release` in `firmware/<board>`.
fn locate(var: &str, board: &str, built: &str, what: &str) -> Result<PathBuf, LinkError> {
    if let Some(p) = std::env::var_os(var) {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(open_err(format!("{var}={} is not a file", p.display())))
        };
    }
    build(board, built, what, &[], &[])
}

/// `built` after `cargo build --release ARGS` with `envs` in
/// `firmware/<board>`.
fn build(
    board: &str,
    built: &str,
    what: &str,
    args: &[&str],
    envs: &[(&str, &str)],
) -> Result<PathBuf, LinkError> {
    let dir = firmware_dir(board);
    cargo_build_release_with(&dir, what, LINK, args, envs)?;
    let path = dir.join(built);
    if path.is_file() {
        Ok(path)
    } else {
        Err(open_err(format!(
            "the build of {what} did not produce {}",
            path.display()
        )))
    }
}

/// The virtual board's binary (`DELTA_VBOARD`, or built in
/// `firmware/vboard`: unicorn's build needs `libclang-dev` and `cmake`).
pub fn locate_or_build_vboard() -> Result<PathBuf, LinkError> {
    locate(
        "DELTA_VBOARD",
        "vboard",
        "target/release/delta-vboard",
        "the virtual board",
    )
}

/// The board image's rate when none is asked for, Hz (the image's
/// `link::TICK_RATE_HZ` without `DELTA_TICK_RATE_HZ`).
pub const DEFAULT_RATE_HZ: u32 = 1000;

/// The board image (`DELTA_VBOARD_ELF`, or the release build of
/// `firmware/stm32f407`) at [`DEFAULT_RATE_HZ`].
pub fn locate_or_build_image() -> Result<PathBuf, LinkError> {
    locate_or_build_image_at(DEFAULT_RATE_HZ)
}

/// The board image ticking at `rate_hz`: `DELTA_VBOARD_ELF` when set (its
/// rate is checked when it answers `Hello`), else the release build of
/// `firmware/stm32f407`, for a rate other than [`DEFAULT_RATE_HZ`] with
/// `DELTA_TICK_RATE_HZ=<rate>` into `target/tick-<rate>hz` (so that the
/// images of two rates do not replace each other).
pub fn locate_or_build_image_at(rate_hz: u32) -> Result<PathBuf, LinkError> {
    if rate_hz == DEFAULT_RATE_HZ || std::env::var_os("DELTA_VBOARD_ELF").is_some() {
        return locate(
            "DELTA_VBOARD_ELF",
            "stm32f407",
            "target/thumbv7em-none-eabihf/release/delta-firmware-stm32f407",
            "the stm32f407 firmware",
        );
    }
    let target = format!("target/tick-{rate_hz}hz");
    build(
        "stm32f407",
        &format!("{target}/thumbv7em-none-eabihf/release/delta-firmware-stm32f407"),
        &format!("the stm32f407 firmware at {rate_hz} Hz"),
        &["--target-dir", &target],
        &[("DELTA_TICK_RATE_HZ", &rate_hz.to_string())],
    )
}

/// Settings of a [`VboardStream`].
#[derive(Debug, Clone, Copy)]
pub struct VboardOptions {
    /// The board waits once its USART2 TX has been idle this many control
    /// periods and the host has sent nothing since (`delta-vboard
    /// --host-window`); `None`: free running on the wall clock, as a real
    /// board.
    pub host_window_periods: Option<u64>,
    /// Timeouts and retries of the protocol.
    pub client: ClientOptions,
}

impl Default for VboardOptions {
    fn default() -> Self {
        Self {
            host_window_periods: Some(DEFAULT_HOST_WINDOW_PERIODS),
            client: ClientOptions {
                reply_timeout: Duration::from_secs(2),
                ..crate::serial::serial_client_options()
            },
        }
    }
}

/// The socket to the virtual board's USART2, owning the board's process
/// (killed when the stream is dropped).
#[derive(Debug)]
pub struct VboardStream {
    stream: TcpStream,
    child: Child,
    stderr: Option<JoinHandle<String>>,
}

impl VboardStream {
    /// Builds what is missing, starts the board and connects (the board
    /// boots 300 ms of virtual time before it listens).
    pub fn start(options: &VboardOptions) -> Result<Self, LinkError> {
        let bin = locate_or_build_vboard()?;
        let elf = locate_or_build_image()?;
        let port = free_port(LINK)?;
        let mut args = vec!["--serve".to_string(), port.to_string()];
        if let Some(w) = options.host_window_periods {
            args.extend(["--host-window".to_string(), w.to_string()]);
        }
        let (mut child, stderr) = spawn(&bin, &elf, &args)?;
        // Generous: the boot is ~0.1 s of CPU; a loaded machine may take
        // much longer, and nothing under test is timed here.
        let deadline = Instant::now() + Duration::from_secs(60);
        let stream = loop {
            match TcpStream::connect(("127.0.0.1", port)) {
                Ok(s) => break s,
                Err(e) => {
                    let exited = child.try_wait().ok().flatten();
                    if exited.is_some() || Instant::now() >= deadline {
                        let _ = child.kill();
                        let status = child.wait().map(|s| s.to_string()).unwrap_or_default();
                        let log = stderr.and_then(|h| h.join().ok()).unwrap_or_default();
                        return Err(open_err(format!(
                            "cannot connect to the virtual board's USART2 on port {port}: {e}; the board exited ({status}): {}",
                            log.trim()
                        )));
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        };
        let me = Self {
            stream,
            child,
            stderr,
        };
        me.stream
            .set_nodelay(true)
            .and_then(|()| me.stream.set_read_timeout(Some(Duration::from_millis(20))))
            .map_err(|source| LinkError::Io {
                link: LINK.into(),
                source,
            })?;
        Ok(me)
    }

    /// Starts the board and opens the session (handshake).
    pub fn connect(options: &VboardOptions) -> Result<Client<Self>, LinkError> {
        Client::connect(Self::start(options)?, options.client, LINK)
    }
}

impl Read for VboardStream {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.stream.read(buf)
    }
}

impl Write for VboardStream {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.stream.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.stream.flush()
    }
}

impl Transport for VboardStream {}

impl Drop for VboardStream {
    fn drop(&mut self) {
        // Hang up: the board ends its session and exits; kill it if not.
        let _ = self.stream.shutdown(std::net::Shutdown::Both);
        let deadline = Instant::now() + Duration::from_secs(2);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
        if let Some(h) = self.stderr.take() {
            let _ = h.join();
        }
    }
}

/// The wire of `delta-vboard --lockstep` (`firmware/vboard/src/lockstep.rs`):
/// the board's USART2 bytes and its control periods on one socket. As the
/// protocol [`Client`]'s transport, a write delivers host bytes to USART2 RX
/// and returns at once with what the board answered (the board takes them
/// with its timers held); a read returns those bytes, and times out when
/// they are used up ([`Transport::drained`]: nothing more can arrive until
/// the host writes or steps).
#[derive(Debug)]
pub struct LockstepPort {
    stream: TcpStream,
    rx: std::collections::VecDeque<u8>,
}

impl LockstepPort {
    fn io(e: io::Error) -> LinkError {
        LinkError::Io {
            link: LINK.into(),
            source: e,
        }
    }

    fn read_n(&mut self, n: usize) -> Result<Vec<u8>, LinkError> {
        let mut v = vec![0u8; n];
        self.stream.read_exact(&mut v).map_err(Self::io)?;
        Ok(v)
    }

    /// Reads `S` u32 n, n bytes (or the board's `E` message) into the
    /// receive buffer.
    fn read_sent(&mut self, tag: u8) -> Result<(), LinkError> {
        let got = self.read_n(1)?[0];
        let n = self.read_n(4)?;
        let n = u32::from_le_bytes([n[0], n[1], n[2], n[3]]) as usize;
        let bytes = self.read_n(n)?;
        if got == b'E' {
            return Err(LinkError::Protocol {
                link: LINK.into(),
                reason: String::from_utf8_lossy(&bytes).into_owned(),
            });
        }
        if got != tag {
            return Err(LinkError::Protocol {
                link: LINK.into(),
                reason: format!("the virtual board answered {got:#04x}, not {tag:#04x}"),
            });
        }
        self.rx.extend(bytes);
        Ok(())
    }

    fn frame_bytes(frame: &delta_proto::SensorFrame) -> Vec<u8> {
        let mut v = Vec::with_capacity(18);
        for c in frame.encoder_counts {
            v.extend(c.to_le_bytes());
        }
        for c in frame.force_counts {
            v.extend(c.to_le_bytes());
        }
        v
    }

    /// Boots the board with its sensors at `frame` (what it sent meanwhile
    /// is discarded).
    fn boot(&mut self, frame: &delta_proto::SensorFrame) -> Result<(), LinkError> {
        let mut msg = vec![b'B'];
        msg.extend(Self::frame_bytes(frame));
        self.stream.write_all(&msg).map_err(Self::io)?;
        self.read_sent(b'S')?;
        self.rx.clear();
        Ok(())
    }

    /// `rx` to USART2 RX, then one control period of the board with its
    /// sensors at `frame`; what USART2 sent goes to the receive buffer.
    pub fn step(&mut self, frame: &delta_proto::SensorFrame, rx: &[u8]) -> Result<BoardStep, LinkError> {
        let mut msg = vec![b'T'];
        msg.extend(Self::frame_bytes(frame));
        msg.extend((rx.len() as u16).to_le_bytes());
        msg.extend(rx);
        self.stream.write_all(&msg).map_err(Self::io)?;
        let tag = self.read_n(1)?[0];
        if tag != b'A' {
            let n = self.read_n(4)?;
            let n = u32::from_le_bytes([n[0], n[1], n[2], n[3]]) as usize;
            let text = self.read_n(n)?;
            return Err(LinkError::Protocol {
                link: LINK.into(),
                reason: String::from_utf8_lossy(&text).into_owned(),
            });
        }
        let h = self.read_n(16)?;
        let duty = [0, 1, 2].map(|i| i16::from_le_bytes([h[2 * i], h[2 * i + 1]]));
        let flags = h[7];
        let step = BoardStep {
            actuation: delta_proto::Actuation {
                duty,
                brake: h[6] != 0,
            },
            drivers_enabled: flags & 1 != 0,
            moe: flags & 2 != 0,
            reset: flags & 4 != 0,
            at_reset: (flags & 4 != 0).then_some(OutputsAtReset {
                drivers_enabled: flags & 8 != 0,
                moe: flags & 16 != 0,
                duty_nonzero: flags & 32 != 0,
            }),
            tick_instructions: u32::from_le_bytes([h[8], h[9], h[10], h[11]]),
        };
        let n = u32::from_le_bytes([h[12], h[13], h[14], h[15]]) as usize;
        let bytes = self.read_n(n)?;
        self.rx.extend(bytes);
        Ok(step)
    }

    /// An injection (see [`BoardInjection`]).
    pub fn inject(&mut self, what: BoardInjection) -> Result<(), LinkError> {
        self.stream.write_all(&[b'I', what as u8]).map_err(Self::io)?;
        self.read_sent(b'S')
    }
}

impl Read for LockstepPort {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.rx.is_empty() {
            return Err(io::ErrorKind::WouldBlock.into());
        }
        let n = buf.len().min(self.rx.len());
        for (b, v) in buf.iter_mut().zip(self.rx.drain(..n)) {
            *b = v;
        }
        Ok(n)
    }
}

impl Write for LockstepPort {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = buf.len().min(u16::MAX as usize);
        let mut msg = vec![b'R'];
        msg.extend((n as u16).to_le_bytes());
        msg.extend(&buf[..n]);
        self.stream.write_all(&msg)?;
        self.read_sent(b'S').map_err(io::Error::other)?;
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Transport for LockstepPort {
    fn drained(&self) -> bool {
        self.rx.is_empty()
    }
}

/// The board image on the virtual board as a lockstep device, the plant on
/// the host (`host-sim run --link vboard`): `delta-vboard ELF --lockstep
/// PORT`, one control period per [`DeviceLink::tick`] with the host's
/// sensor frame, answered with the drive of the board's outputs and the
/// telemetry the board sent for that tick over its UART
/// (`firmware/vboard/src/lockstep.rs`: between ticks the board's timers are
/// held while its UART carries the host's frames and its answers, so a
/// command takes effect before the next tick; the tick's telemetry is due
/// every tick). Nothing depends on the host's speed.
#[derive(Debug)]
pub struct VboardLink {
    client: Option<Client<FaultInjector<LockstepPort>>>,
    /// The plan of the injector on the host's bytes, when link faults
    /// are injected ([`VboardLink::start_with_link_faults`]).
    plan: Option<Arc<Mutex<Plan>>>,
    child: Option<Child>,
    stderr: Option<JoinHandle<String>>,
    info: crate::client::DeviceInfo,
    period_us: u64,
    /// The host's frame bytes (a heartbeat) sent before each step.
    keepalive: Vec<u8>,
    /// The last step's facts.
    pub last_step: Option<BoardStep>,
    /// Steps run.
    pub steps: u64,
    /// Instructions of the control tick of every step in Active, in order.
    pub tick_instructions: Vec<u32>,
    /// The last telemetry record, and whether a hung tick was injected
    /// (then a step without a record repeats it: the board's tick, which
    /// sends them, never returns).
    last_telemetry: Option<delta_proto::Telemetry>,
    hung: bool,
    /// Steps whose telemetry record was lost on the link (link faults).
    telemetry_lost: u64,
}

impl VboardLink {
    /// Builds what is missing, starts `delta-vboard --lockstep` on the
    /// image ticking at `rate_hz` ([`locate_or_build_image_at`]), boots the
    /// board with its sensors at `boot_frame` (the host plant's at
    /// power-up) and opens the session; an image that reports another rate
    /// in its `HelloReply` is [`LinkError::Open`].
    pub fn start(boot_frame: &delta_proto::SensorFrame, rate_hz: u32) -> Result<Self, LinkError> {
        Self::open(boot_frame, rate_hz, false)
    }

    /// [`VboardLink::start`] with a fault injector on the host's bytes
    /// (both ways, the heartbeat of every step included), its plan given by
    /// [`DeviceLink::injector`]: the link faults of `host-sim run --faults`
    /// on the board's own UART. The client retransmits up to 20 times (a
    /// lost frame costs no time: the board answers between two ticks).
    pub fn start_with_link_faults(
        boot_frame: &delta_proto::SensorFrame,
        rate_hz: u32,
    ) -> Result<Self, LinkError> {
        Self::open(boot_frame, rate_hz, true)
    }

    fn open(
        boot_frame: &delta_proto::SensorFrame,
        rate_hz: u32,
        link_faults: bool,
    ) -> Result<Self, LinkError> {
        let bin = locate_or_build_vboard()?;
        let elf = locate_or_build_image_at(rate_hz)?;
        let port = free_port(LINK)?;
        let (child, stderr) = spawn(&bin, &elf, &["--lockstep".to_string(), port.to_string()])?;
        let mut me = Self {
            client: None,
            plan: None,
            child: Some(child),
            stderr,
            info: crate::client::DeviceInfo::UNKNOWN,
            period_us: 1,
            keepalive: Vec::new(),
            last_step: None,
            steps: 0,
            tick_instructions: Vec::new(),
            last_telemetry: None,
            hung: false,
            telemetry_lost: 0,
        };
        // Generous: nothing under test is timed here.
        let deadline = Instant::now() + Duration::from_secs(60);
        let stream = loop {
            match TcpStream::connect(("127.0.0.1", port)) {
                Ok(s) => break s,
                Err(e) => {
                    let exited = me.child.as_mut().and_then(|c| c.try_wait().ok().flatten());
                    if exited.is_some() || Instant::now() >= deadline {
                        let log = me.end();
                        return Err(open_err(format!(
                            "cannot connect to the virtual board on port {port}: {e}; {log}"
                        )));
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        };
        let _ = stream.set_nodelay(true);
        let mut port = LockstepPort {
            stream,
            rx: std::collections::VecDeque::new(),
        };
        let opened = port.boot(boot_frame).and_then(|()| {
            let (port, plan) = FaultInjector::new(port);
            me.plan = link_faults.then_some(plan);
            Client::connect(
                port,
                ClientOptions {
                    reply_timeout: Duration::from_secs(2),
                    max_attempts: if link_faults {
                        20
                    } else {
                        ClientOptions::default().max_attempts
                    },
                    ..ClientOptions::default()
                },
                LINK,
            )
        });
        let opened = opened.and_then(|client| {
            let reported = client.info().tick_rate_hz;
            if reported == rate_hz {
                Ok(client)
            } else {
                Err(open_err(format!(
                    "the board image {} ticks at {reported} Hz, not the {rate_hz} Hz asked for",
                    elf.display()
                )))
            }
        });
        match opened {
            Ok(client) => {
                me.info = client.info();
                me.period_us = client.period_us();
                me.client = Some(client);
                let mut buf = [0u8; delta_proto::MAX_FRAME];
                me.keepalive = delta_proto::encode_host(&delta_proto::HostMsg::Heartbeat, &mut buf)
                    .map(<[u8]>::to_vec)
                    .unwrap_or_default();
                Ok(me)
            }
            Err(e) => {
                let log = me.end();
                Err(open_err(format!("{e}; {log}")))
            }
        }
    }

    fn client(&mut self) -> Result<&mut Client<FaultInjector<LockstepPort>>, LinkError> {
        self.client
            .as_mut()
            .ok_or_else(|| LinkError::Closed { link: LINK.into() })
    }

    /// An injection into the board (see [`BoardInjection`]).
    pub fn inject(&mut self, what: BoardInjection) -> Result<(), LinkError> {
        self.hung |= what == BoardInjection::Hang;
        self.client()?.stream_mut().inner_mut().inject(what)
    }

    /// Hangs up and collects the board's exit status and stderr.
    fn end(&mut self) -> String {
        self.client = None;
        let Some(mut child) = self.child.take() else {
            return String::new();
        };
        let deadline = Instant::now() + Duration::from_secs(2);
        let status = loop {
            match child.try_wait() {
                Ok(Some(s)) => break s.to_string(),
                Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(10)),
                _ => {
                    let _ = child.kill();
                    let _ = child.wait();
                    break "killed".into();
                }
            }
        };
        let log = self.stderr.take().and_then(|h| h.join().ok()).unwrap_or_default();
        format!("the virtual board exited ({status}): {}", log.trim())
    }
}

impl DeviceLink for VboardLink {
    fn command(&mut self, command: delta_proto::Command) -> Result<(), LinkError> {
        self.client()?.command(command)
    }

    fn tick(&mut self, _now_us: u64, frame: &delta_proto::SensorFrame) -> Result<TickReply, LinkError> {
        let keepalive = std::mem::take(&mut self.keepalive);
        let client = self.client()?;
        // The heartbeat through the injector, as the host's other frames.
        let stream = client.stream_mut();
        let rx = stream.filter_tx(&keepalive);
        let step = stream.inner_mut().step(frame, &rx);
        self.keepalive = keepalive;
        let step = step?;
        self.steps += 1;
        self.last_step = Some(step);
        if step.reset {
            // The board rebooted: its session (and telemetry) is gone.
            return Err(LinkError::BoardReset {
                link: LINK.into(),
                step: self.steps,
            });
        }
        let client = self.client()?;
        // Every tick's record is due: one per step (a reset's boot adds none).
        let mut telemetry = None;
        while let Some(t) = client.next_telemetry(Duration::from_secs(1))? {
            telemetry = Some(t);
        }
        if telemetry.is_some_and(|t| t.state == delta_proto::StateId::Active) {
            self.tick_instructions.push(step.tick_instructions);
        }
        if telemetry.is_none() && (self.hung || self.plan.is_some()) {
            // A hung tick sends none; under link faults the record may be
            // lost on the way (counted): the last one stands in.
            self.telemetry_lost += u64::from(!self.hung);
            telemetry = self.last_telemetry;
        }
        self.last_telemetry = telemetry;
        let telemetry = telemetry.ok_or_else(|| LinkError::Protocol {
            link: LINK.into(),
            reason: format!("the board sent no telemetry in step {}", self.steps),
        })?;
        Ok(TickReply {
            actuation: step.actuation,
            telemetry,
            // The image's identification samples are not carried by the
            // lockstep wire: `host-sim identify --link vboard` is refused
            // at the first identifying tick without one.
            ident: None,
        })
    }

    fn name(&self) -> String {
        LINK.into()
    }

    fn inject_board(&mut self, what: BoardInjection) -> Result<(), LinkError> {
        self.inject(what)
    }

    fn board_step(&self) -> Option<BoardStep> {
        self.last_step
    }

    fn injector(&self) -> Option<Arc<Mutex<Plan>>> {
        self.plan.clone()
    }

    fn info(&self) -> crate::client::DeviceInfo {
        self.info
    }

    fn period_us(&self) -> u64 {
        self.period_us
    }

    fn force_command(&mut self, seq: u32, force_n: [f32; 3]) -> Result<(), LinkError> {
        self.client()?.force_command(seq, force_n)
    }

    fn upload_scene(
        &mut self,
        generation: u32,
        objects: &[delta_proto::Object<f32>],
    ) -> Result<Result<(), delta_proto::SceneRefusal>, LinkError> {
        self.client()?.upload_scene(generation, objects)
    }

    fn specs(&mut self) -> Result<delta_proto::Specs, LinkError> {
        self.client()?.specs()
    }

    fn last_state(&self) -> Option<delta_proto::HapticState> {
        self.client.as_ref().and_then(Client::last_state)
    }

    fn link_errors(&self) -> u64 {
        self.client.as_ref().map_or(0, |c| c.stats().total()) + self.telemetry_lost
    }

    fn stats(&self) -> Option<crate::client::LinkStats> {
        self.client.as_ref().map(Client::stats)
    }

    fn finish(&mut self) -> Result<Option<String>, LinkError> {
        let mut ticks: Vec<u32> = self.tick_instructions.clone();
        ticks.sort_unstable();
        let median = ticks.get(ticks.len() / 2).copied().unwrap_or(0);
        let max = ticks.last().copied().unwrap_or(0);
        let log = self.end();
        Ok(Some(format!(
            "vboard: steps={} active_ticks={} tick_instructions_median={median} tick_instructions_max={max}\n{log}\n",
            self.steps,
            ticks.len()
        )))
    }
}

impl Drop for VboardLink {
    fn drop(&mut self) {
        let _ = self.end();
    }
}
