//! `delta-vboard ELF --serve PORT`: the virtual board with the plant in the
//! loop as a device on a loopback TCP socket, USART2 bridged to it: the
//! host applications' `vboard` link (`delta_link::vboard`) spawns it, as
//! it spawns QEMU, and talks the board's own protocol to it.
//!
//! **Sequence.** The board boots (the image's `init`, [`BOOT_PERIODS`]
//! control periods of virtual time, unpaced) before the socket listens, so
//! the host's handshake finds a running board. Then each control period:
//! the bytes the host sent since the last period go to USART2 RX (at the
//! UART's 115 200 Bd, [`Board::send`]), the board and its plant run one
//! period ([`PlantLoop::run_free`]: nobody on the handle), and what USART2
//! sent leaves on the socket.
//!
//! **Time.** The board is free running: its periods are paced by the wall
//! clock (sleeping to each period's start; a board that falls more than two
//! periods behind does not burst, it goes on from there, as the emulator
//! does). With a host window of W periods (`--host-window W`), the board
//! waits once it has sent something the host has not answered: when
//! USART2's TX has been idle for W periods, no host byte is arriving on
//! RX, and the host has sent nothing since that TX ended (the host API
//! answers every sample with a command or a heartbeat, and sends a
//! heartbeat every 4 ms while it waits). So each frame the board sends is
//! answered at the same point of the board's time however slow the host
//! is (lockstep at the frames' granularity), and a request is received,
//! answered and its reply sent before the board waits. A real board never
//! waits; `delta_link::emulator`'s `host_window_ticks` is the emulator's
//! counterpart. The session ends when the host closes the socket.

use std::io::{self, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::time::{Duration, Instant};

use crate::periph::CORE_HZ;
use crate::plant::{PlantLoop, PERIOD_CYCLES};
use crate::Board;

/// Control periods the board boots for before the socket listens (300 ms:
/// `init`'s 64 ms force-sensor tare included).
pub const BOOT_PERIODS: u64 = 300;

/// What a [`serve`] session did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServeStats {
    /// Control periods run after the boot.
    pub periods: u64,
    /// Bytes received from the host.
    pub received_bytes: u64,
    /// Bytes sent to the host.
    pub sent_bytes: u64,
    /// Periods the board fell more than two periods behind the wall clock.
    pub late: u64,
    /// Times the board waited for a silent host (host window).
    pub waits: u64,
}

fn is_timeout(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut | io::ErrorKind::Interrupted
    )
}

/// Boots `board` with the plant, listens on 127.0.0.1:`port`, accepts one
/// host and serves it until it hangs up (see the module documentation).
/// `ready` is called once the socket listens.
pub fn serve(
    board: Board,
    port: u16,
    host_window: Option<u64>,
    ready: impl FnOnce(),
) -> Result<ServeStats, String> {
    let mut lp = PlantLoop::new(board).map_err(|e| e.to_string())?;
    lp.run_free(BOOT_PERIODS).map_err(|e| e.to_string())?;
    let stream = accept_host(port, ready)?;
    session(&mut lp, stream, host_window)
}

/// Listens on 127.0.0.1:`port`, calls `ready` once it listens, and
/// accepts one host (`--serve` and `--lockstep`).
pub(crate) fn accept_host(port: u16, ready: impl FnOnce()) -> Result<TcpStream, String> {
    let listener =
        TcpListener::bind(("127.0.0.1", port)).map_err(|e| format!("cannot listen on port {port}: {e}"))?;
    ready();
    let (stream, _) = listener
        .accept()
        .map_err(|e| format!("cannot accept the host on port {port}: {e}"))?;
    Ok(stream)
}

fn session(
    lp: &mut PlantLoop,
    mut stream: TcpStream,
    host_window: Option<u64>,
) -> Result<ServeStats, String> {
    let io_err = |e: io::Error| format!("the host's socket failed: {e}");
    stream.set_nodelay(true).map_err(io_err)?;
    stream.set_nonblocking(true).map_err(io_err)?;
    let period = Duration::from_nanos(PERIOD_CYCLES * 1_000_000_000 / CORE_HZ);
    let mut stats = ServeStats::default();
    let mut buf = [0u8; 1024];
    // The host sent a byte since USART2's TX last moved one.
    let mut answered = true;
    // Periods since USART2's TX last moved a byte.
    let mut since_tx = 0u64;
    let mut next = Instant::now();
    loop {
        // What the host sent since the last period.
        loop {
            match stream.read(&mut buf) {
                Ok(0) => return Ok(stats),
                Ok(n) => {
                    stats.received_bytes += n as u64;
                    answered = true;
                    lp.board.send(&buf[..n]);
                }
                Err(e) if is_timeout(&e) => break,
                Err(e) if e.kind() == io::ErrorKind::ConnectionReset => return Ok(stats),
                Err(e) => return Err(io_err(e)),
            }
        }
        let rx_busy = lp.board.periph().rx_busy();
        if host_window.is_some_and(|w| !answered && since_tx >= w && !rx_busy) {
            // Wait for the host; no period, and no burst afterwards.
            stats.waits += 1;
            std::thread::sleep(Duration::from_micros(100));
            next = Instant::now();
            continue;
        }
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else if now - next > 2 * period {
            stats.late += 1;
            next = now;
        }
        next += period;
        lp.run_free(1).map_err(|e| e.to_string())?;
        stats.periods += 1;
        if lp.board.periph().tx_busy() {
            since_tx = 0;
            answered = false;
        } else {
            since_tx += 1;
        }
        let out = lp.board.take_sent();
        if !out.is_empty() {
            match write_all(&mut stream, &out) {
                Ok(()) => stats.sent_bytes += out.len() as u64,
                // The host hung up.
                Err(e) if host_hung_up(&e) => return Ok(stats),
                Err(e) => return Err(io_err(e)),
            }
        }
    }
}

/// The host closed its end of the socket: a read at its end, a write to
/// a closed or reset connection (a normal end of a session, not an error).
pub(crate) fn host_hung_up(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::UnexpectedEof | io::ErrorKind::BrokenPipe | io::ErrorKind::ConnectionReset
    )
}

/// Writes `bytes` on the non-blocking socket (a few bytes per period: the
/// UART's rate; waits only while the host's receive buffer is full).
fn write_all(stream: &mut TcpStream, mut bytes: &[u8]) -> io::Result<()> {
    while !bytes.is_empty() {
        match stream.write(bytes) {
            Ok(0) => return Err(io::ErrorKind::WriteZero.into()),
            Ok(n) => bytes = &bytes[n..],
            Err(e) if is_timeout(&e) => std::thread::sleep(Duration::from_micros(100)),
            Err(e) => return Err(e),
        }
    }
    Ok(())
}
