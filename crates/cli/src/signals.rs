//! SIGINT (Ctrl-C) and SIGTERM (a batch scheduler's preemption, `kill`): the first one asks
//! the command to stop cleanly, a second one stops the process at once.
//!
//! A command calls [`install`] before its first simulation and asks [`stop_requested`]
//! before starting each run (a campaign's runner does so through its `should_stop` hook).
//! On the first signal no new run starts, the runs in flight finish (a campaign journals
//! them), nothing half-written is left (every result file is written atomically), and the
//! command ends with [`Signal::exit_code`]: 130 for SIGINT, 143 for SIGTERM, the shell's
//! `128 + signal number`. A second signal while it winds down exits at once with the same
//! code; a campaign's journal then lacks at most the runs in flight, and its last line may
//! be torn, which `--resume` cuts off.

use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::OnceLock;

/// A signal that stops a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGINT, Ctrl-C in a terminal.
    Interrupt,
    /// SIGTERM, what `kill` and batch schedulers send.
    Terminate,
}

impl Signal {
    /// `SIGINT` or `SIGTERM`.
    pub fn name(self) -> &'static str {
        match self {
            Signal::Interrupt => "SIGINT",
            Signal::Terminate => "SIGTERM",
        }
    }

    /// The signal's number on Linux and the BSDs.
    pub fn number(self) -> i32 {
        match self {
            Signal::Interrupt => 2,
            Signal::Terminate => 15,
        }
    }

    /// The exit code of a command it stopped: `128 + number` (130, 143), as a shell reports a
    /// process killed by it.
    pub fn exit_code(self) -> u8 {
        128 + self.number() as u8
    }

    fn from_number(n: i32) -> Option<Signal> {
        match n {
            2 => Some(Signal::Interrupt),
            15 => Some(Signal::Terminate),
            _ => None,
        }
    }
}

/// The number of the first stop signal received (0: none).
static RECEIVED: AtomicI32 = AtomicI32::new(0);
static INSTALLED: OnceLock<()> = OnceLock::new();

/// Installs the handlers of SIGINT and SIGTERM, once per process (later calls do nothing).
/// From then on, the first of them sets the flag that [`stop_requested`] reads and says on
/// standard error that the command is stopping; a second one exits at once. Where the
/// handlers cannot be installed, a warning says so and the signals keep their default
/// action (the process ends at once).
pub fn install() {
    INSTALLED.get_or_init(|| {
        if let Err(e) = install_handlers() {
            eprintln!("warning: cannot handle SIGINT and SIGTERM ({e}): they stop uam at once");
        }
    });
}

#[cfg(unix)]
fn install_handlers() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("uam-signals".into())
        .spawn(move || {
            for n in signals.forever() {
                let Some(s) = Signal::from_number(n) else {
                    continue;
                };
                if RECEIVED
                    .compare_exchange(0, n, Ordering::SeqCst, Ordering::SeqCst)
                    .is_ok()
                {
                    eprintln!(
                        "\n{}: stopping once the runs in flight finish (send it again to stop at once)",
                        s.name()
                    );
                } else {
                    eprintln!("\n{} again: stopping at once", s.name());
                    std::process::exit(i32::from(s.exit_code()));
                }
            }
        })?;
    Ok(())
}

#[cfg(not(unix))]
fn install_handlers() -> std::io::Result<()> {
    Err(std::io::Error::other("not supported on this platform"))
}

/// The first stop signal received since [`install`], if any.
pub fn received() -> Option<Signal> {
    Signal::from_number(RECEIVED.load(Ordering::SeqCst))
}

/// Whether a stop signal was received: cheap enough to ask before every run.
pub fn stop_requested() -> bool {
    RECEIVED.load(Ordering::Relaxed) != 0
}
