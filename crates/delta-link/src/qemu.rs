//! [`QemuLink`]: processor in the loop with the firmware of `firmware/qemu`
//! running in `qemu-system-arm` (`mps2-an386`, Cortex-M4F), UART0 on a
//! loopback TCP socket, the protocol [`Client`] on top.
//!
//! QEMU runs with `-icount shift=0`, so the firmware's SysTick measurements
//! of `App::tick` are deterministic instruction counts; the firmware prints
//! them with semihosting when the session ends, and they are kept in
//! [`QemuLink::firmware_report`].
use std::io::Read;
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process, Stdio};
use std::sync::Mutex;
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

use delta_proto::{Command, HapticState, Object, SceneRefusal, SensorFrame, Specs};

use crate::client::{Client, ClientOptions, DeviceInfo, LinkStats, TickReply, Transport};
use crate::device::DeviceLink;
use crate::error::LinkError;

/// The QEMU binary.
pub const QEMU: &str = "qemu-system-arm";

/// The firmware crate, relative to this crate.
fn firmware_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../firmware/qemu")
}

/// The number `key=N` on the first line of the firmware's exit report
/// ([`QemuLink::firmware_report`]) that starts with `line` (e.g.
/// `report_field(r, "pil: session", "ticks")`), if there is one.
pub fn report_field(report: &str, line: &str, key: &str) -> Option<u64> {
    let l = report.lines().find(|l| l.starts_with(line))?;
    let pat = format!(" {key}=");
    let at = l.find(&pat)? + pat.len();
    l.get(at..)?.split_whitespace().next()?.parse().ok()
}

/// Where `cargo build --release` in `firmware/qemu` puts the image.
pub fn firmware_elf_path() -> PathBuf {
    firmware_dir().join("target/thumbv7em-none-eabihf/release/delta-firmware-qemu")
}

fn newest_mtime(path: &Path, newest: &mut SystemTime) {
    let Ok(meta) = std::fs::metadata(path) else { return };
    if meta.is_dir() {
        if path.file_name().is_some_and(|n| n == "target") {
            return;
        }
        if let Ok(entries) = std::fs::read_dir(path) {
            for e in entries.flatten() {
                newest_mtime(&e.path(), newest);
            }
        }
    } else if let Ok(m) = meta.modified() {
        *newest = (*newest).max(m);
    }
}

/// The firmware image, built first (`cargo build --release` in
/// `firmware/qemu`, noted on stderr) when it is missing or older than its
/// sources or the crates it uses.
pub fn locate_or_build_firmware() -> Result<PathBuf, LinkError> {
    static LOCK: Mutex<()> = Mutex::new(());
    let _guard = LOCK.lock().unwrap_or_else(|p| p.into_inner());
    let elf = firmware_elf_path();
    let dir = firmware_dir();
    let mut newest = SystemTime::UNIX_EPOCH;
    for p in [
        "src",
        "Cargo.toml",
        "Cargo.lock",
        "build.rs",
        "memory.x",
        ".cargo",
    ] {
        newest_mtime(&dir.join(p), &mut newest);
    }
    for krate in ["delta-core", "delta-proto", "delta-controller"] {
        let k = dir.join("../../crates").join(krate);
        newest_mtime(&k.join("src"), &mut newest);
        newest_mtime(&k.join("Cargo.toml"), &mut newest);
    }
    let built = std::fs::metadata(&elf).and_then(|m| m.modified()).ok();
    if built.is_some_and(|b| b >= newest) {
        return Ok(elf);
    }
    cargo_build_release(&dir, "the QEMU firmware", "qemu")?;
    if !elf.exists() {
        return Err(LinkError::Open {
            link: "qemu".into(),
            reason: format!("the firmware build did not produce {}", elf.display()),
        });
    }
    Ok(elf)
}

/// Runs `cargo build --release` in the cargo workspace `dir` (noted on
/// stderr as building `what`), with the caller's cargo and none of its
/// target, flag or tick-rate settings; a failure is [`LinkError::Open`] on
/// `link`.
pub(crate) fn cargo_build_release(dir: &Path, what: &str, link: &str) -> Result<(), LinkError> {
    cargo_build_release_with(dir, what, link, &[], &[])
}

/// [`cargo_build_release`] with more arguments and environment variables.
pub(crate) fn cargo_build_release_with(
    dir: &Path,
    what: &str,
    link: &str,
    args: &[&str],
    envs: &[(&str, &str)],
) -> Result<(), LinkError> {
    let shown: String = envs.iter().map(|(k, v)| format!("{k}={v} ")).collect();
    eprintln!(
        "delta-haptics: building {what} ({shown}cargo build --release{} in {})",
        args.iter().map(|a| format!(" {a}")).collect::<String>(),
        dir.display()
    );
    let open_err = |reason: String| LinkError::Open {
        link: link.into(),
        reason,
    };
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Process::new(cargo)
        .args(["build", "--release"])
        .args(args)
        .current_dir(dir)
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("CARGO_BUILD_TARGET")
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("DELTA_TICK_RATE_HZ")
        .envs(envs.iter().copied())
        .stdout(Stdio::null())
        .status()
        .map_err(|e| open_err(format!("cannot run cargo to build {what}: {e}")))?;
    if !status.success() {
        return Err(open_err(format!(
            "building {what} in {} failed ({status})",
            dir.display()
        )));
    }
    Ok(())
}

/// Checks that `qemu-system-arm` can be run.
pub fn check_qemu() -> Result<(), LinkError> {
    let open_err = |reason: String| LinkError::Open {
        link: "qemu".into(),
        reason,
    };
    match Process::new(QEMU)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
    {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(open_err(format!(
            "{QEMU} not found: install it with `apt-get install qemu-system-arm`"
        ))),
        Err(e) => Err(open_err(format!("cannot run {QEMU}: {e}"))),
    }
}

/// `qemu-system-arm` for the firmware `elf` on `mps2-an386`, UART0 on
/// `serial` (a `-serial` argument: `tcp:...`, `pty`, a device path),
/// semihosting on, deterministic instruction counting (`-icount shift=0`,
/// so the SysTick tick cost is exact), stdio piped.
pub fn qemu_command(elf: &Path, serial: &str) -> Process {
    qemu_command_with_args(elf, serial, &[])
}

/// [`qemu_command`] with boot arguments for the firmware (its semihosting
/// command line, e.g. `--rate-hz=8000`).
pub fn qemu_command_with_args(elf: &Path, serial: &str, firmware_args: &[String]) -> Process {
    let mut semihosting = String::from("enable=on,target=native");
    if !firmware_args.is_empty() {
        semihosting.push_str(",arg=delta-firmware-qemu");
        for a in firmware_args {
            semihosting.push_str(",arg=");
            semihosting.push_str(a);
        }
    }
    let mut c = Process::new(QEMU);
    c.args([
        "-cpu",
        "cortex-m4",
        "-machine",
        "mps2-an386",
        "-nographic",
        "-monitor",
        "none",
    ])
    .arg("-semihosting-config")
    .arg(semihosting)
    .args(["-icount", "shift=0"])
    .args(["-serial", serial])
    .arg("-kernel")
    .arg(elf)
    .stdin(Stdio::null())
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    c
}

/// Settings of a [`QemuLink`].
#[derive(Debug, Clone, Default)]
pub struct QemuOptions {
    /// The firmware image; `None`: [`locate_or_build_firmware`].
    pub elf: Option<PathBuf>,
    /// Timeouts and retries of the protocol.
    pub client: ClientOptions,
    /// The control rate the firmware boots with (its `--rate-hz`
    /// argument), Hz; `None`: its default, 1000. Checked against the rate
    /// the device reports in the handshake.
    pub rate_hz: Option<u32>,
}

/// Processor in the loop with the firmware in QEMU. See the module
/// documentation. `S` is the stream the protocol runs on (the socket, or a
/// wrapper of it for tests).
#[derive(Debug)]
pub struct QemuLink<S: Transport = TcpStream> {
    link: Option<Client<S>>,
    child: Option<Child>,
    stdout: Option<JoinHandle<String>>,
    stderr: Option<JoinHandle<String>>,
    report: Option<String>,
    final_stats: Option<LinkStats>,
    info: DeviceInfo,
    period_us: u64,
}

/// A free loopback TCP port (for a device process to listen on).
pub(crate) fn free_port(link: &str) -> Result<u16, LinkError> {
    let err = |e: std::io::Error| LinkError::Open {
        link: link.into(),
        reason: format!("no free loopback port: {e}"),
    };
    let l = TcpListener::bind("127.0.0.1:0").map_err(err)?;
    l.local_addr().map(|a| a.port()).map_err(err)
}

/// Reads `r` to its end on a thread.
pub(crate) fn collect<R: Read + Send + 'static>(r: Option<R>) -> Option<JoinHandle<String>> {
    r.map(|mut r| {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = r.read_to_string(&mut s);
            s
        })
    })
}

impl QemuLink<TcpStream> {
    /// Starts QEMU with the firmware and opens the session.
    pub fn start(options: &QemuOptions) -> Result<Self, LinkError> {
        Self::start_wrapped(options, |s| s)
    }
}

impl<S: Transport> QemuLink<S> {
    /// Like [`QemuLink::start`], with the socket wrapped by `wrap` (fault
    /// injection in tests).
    pub fn start_wrapped(
        options: &QemuOptions,
        wrap: impl FnOnce(TcpStream) -> S,
    ) -> Result<Self, LinkError> {
        check_qemu()?;
        let elf = match &options.elf {
            Some(p) => p.clone(),
            None => locate_or_build_firmware()?,
        };
        let port = free_port("qemu")?;
        let args: Vec<String> = options
            .rate_hz
            .map(|r| format!("--rate-hz={r}"))
            .into_iter()
            .collect();
        // nodelay: QEMU writes the replies a byte at a time; with Nagle's
        // algorithm on its end each tick waited for the host's delayed ACK
        // (about 40 ms), which made processor-in-the-loop runs 30× slower.
        let serial = format!("tcp:127.0.0.1:{port},server=on,wait=on,nodelay=on");
        let mut child = qemu_command_with_args(&elf, &serial, &args)
            .spawn()
            .map_err(|e| LinkError::Open {
                link: "qemu".into(),
                reason: format!("cannot start {QEMU}: {e}"),
            })?;
        let stdout = collect(child.stdout.take());
        let stderr = collect(child.stderr.take());
        let mut this = Self {
            link: None,
            child: Some(child),
            stdout,
            stderr,
            report: None,
            final_stats: None,
            info: DeviceInfo::UNKNOWN,
            period_us: 1,
        };
        let deadline = Instant::now() + Duration::from_secs(10);
        let stream = loop {
            match TcpStream::connect(("127.0.0.1", port)) {
                Ok(s) => break s,
                Err(e) => {
                    let exited = this.child.as_mut().and_then(|c| c.try_wait().ok().flatten());
                    if exited.is_some() || Instant::now() >= deadline {
                        let why = this.finish();
                        return Err(LinkError::Open {
                            link: "qemu".into(),
                            reason: format!("cannot connect to QEMU's UART0 on port {port}: {e}; {why}"),
                        });
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        };
        let setup = stream
            .set_nodelay(true)
            .and_then(|()| stream.set_read_timeout(Some(Duration::from_millis(20))));
        if let Err(e) = setup {
            this.finish();
            return Err(LinkError::Io {
                link: "qemu".into(),
                source: e,
            });
        }
        match Client::connect(wrap(stream), options.client, "qemu") {
            Ok(link) => {
                let reported = link.info().tick_rate_hz;
                let wanted = options.rate_hz.unwrap_or(1000);
                this.info = link.info();
                this.period_us = link.period_us();
                this.link = Some(link);
                if reported != wanted {
                    let why = this.finish();
                    return Err(LinkError::Open {
                        link: "qemu".into(),
                        reason: format!(
                            "the firmware runs at {reported} Hz, not the requested {wanted} Hz; {why}"
                        ),
                    });
                }
                Ok(this)
            }
            Err(e) => {
                let why = this.finish();
                Err(LinkError::Open {
                    link: "qemu".into(),
                    reason: format!("{e}; {why}"),
                })
            }
        }
    }

    /// The protocol client (its counters, device info, stream).
    pub fn client(&self) -> Option<&Client<S>> {
        self.link.as_ref()
    }

    /// The protocol client, mutable (the application modes' messages).
    pub fn client_mut(&mut self) -> Option<&mut Client<S>> {
        self.link.as_mut()
    }

    /// Ends the session (exit request), waits for QEMU to exit (kills it
    /// after 5 s) and returns the firmware's report (its semihosting
    /// output). Idempotent.
    pub fn shutdown(&mut self) -> Result<String, LinkError> {
        if let Some(mut link) = self.link.take() {
            let _ = link.exit();
            self.final_stats = Some(link.stats());
            // Keep the socket open until QEMU has exited.
            let status = self.wait(Duration::from_secs(5));
            drop(link);
            self.collect_output(status);
        } else if self.child.is_some() {
            let status = self.wait(Duration::from_secs(0));
            self.collect_output(status);
        }
        self.report.clone().ok_or_else(|| LinkError::Open {
            link: "qemu".into(),
            reason: "QEMU produced no report".into(),
        })
    }

    fn wait(&mut self, timeout: Duration) -> String {
        let Some(mut child) = self.child.take() else {
            return "not running".into();
        };
        let deadline = Instant::now() + timeout;
        loop {
            match child.try_wait() {
                Ok(Some(status)) => return format!("QEMU exited: {status}"),
                Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(10)),
                _ => {
                    let _ = child.kill();
                    let _ = child.wait();
                    return "QEMU did not exit in time and was killed".into();
                }
            }
        }
    }

    fn collect_output(&mut self, status: String) {
        let out = self.stdout.take().and_then(|h| h.join().ok()).unwrap_or_default();
        let err = self.stderr.take().and_then(|h| h.join().ok()).unwrap_or_default();
        let mut report = out;
        if !err.trim().is_empty() {
            report.push_str("qemu stderr: ");
            report.push_str(err.trim());
            report.push('\n');
        }
        report.push_str(&status);
        report.push('\n');
        self.report = Some(report);
    }

    fn finish(&mut self) -> String {
        self.link = None;
        let status = self.wait(Duration::from_secs(0));
        self.collect_output(status);
        self.report.clone().unwrap_or_default()
    }

    /// The host-side link counters: live, or as they were at the end of
    /// the session.
    pub fn stats(&self) -> Option<LinkStats> {
        self.link.as_ref().map(Client::stats).or(self.final_stats)
    }

    /// The firmware's semihosting output and QEMU's exit status, once the
    /// session ended ([`QemuLink::shutdown`]).
    pub fn firmware_report(&self) -> Option<String> {
        self.report.clone()
    }

    fn link(&mut self) -> Result<&mut Client<S>, LinkError> {
        self.link
            .as_mut()
            .ok_or_else(|| LinkError::Closed { link: "qemu".into() })
    }
}

impl<S: Transport> DeviceLink for QemuLink<S> {
    fn command(&mut self, command: Command) -> Result<(), LinkError> {
        self.link()?.command(command)
    }

    fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Result<TickReply, LinkError> {
        DeviceLink::tick(self.link()?, now_us, frame)
    }

    fn name(&self) -> String {
        "qemu".into()
    }

    fn info(&self) -> DeviceInfo {
        self.info
    }

    fn period_us(&self) -> u64 {
        self.period_us
    }

    fn force_command(&mut self, seq: u32, force_n: [f32; 3]) -> Result<(), LinkError> {
        self.link()?.force_command(seq, force_n)
    }

    fn upload_scene(
        &mut self,
        generation: u32,
        objects: &[Object<f32>],
    ) -> Result<Result<(), SceneRefusal>, LinkError> {
        self.link()?.upload_scene(generation, objects)
    }

    fn specs(&mut self) -> Result<Specs, LinkError> {
        self.link()?.specs()
    }

    fn last_state(&self) -> Option<HapticState> {
        self.link.as_ref().and_then(Client::last_state)
    }

    fn link_errors(&self) -> u64 {
        self.stats().map_or(0, |s| s.total())
    }

    fn stats(&self) -> Option<LinkStats> {
        QemuLink::stats(self)
    }

    fn finish(&mut self) -> Result<Option<String>, LinkError> {
        Ok(Some(self.shutdown()?))
    }

    fn idle(&mut self, idle_us: u64) -> Result<Option<delta_proto::Actuation>, LinkError> {
        self.link()?.idle(idle_us)
    }
}

impl<S: Transport> Drop for QemuLink<S> {
    fn drop(&mut self) {
        let _ = self.shutdown();
    }
}
