//! SIGINT/SIGTERM handling of the binary: an interrupted run loses nothing.
//!
//! [`install`] starts one thread that waits for SIGINT or SIGTERM (through
//! `signal_hook::iterator`, so no code runs inside the signal handler
//! itself). On a signal it calls [`rcv_est::io::output::interrupt`], which
//! stops every atomic write from being published and removes the temporary
//! `.NAME.part-PID` files being written, then exits with 128 + the signal
//! number (130 for SIGINT, 143 for SIGTERM), as a shell reports a process
//! killed by that signal. Outputs already complete under their final names
//! stay; nothing half-written remains.
use anyhow::Context;
use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

/// The exit code of a run interrupted by `signo`: 128 + signo.
pub fn exit_code(signo: i32) -> i32 {
    128 + signo
}

/// Installs the handler (call once, at the start of `main`).
pub fn install() -> anyhow::Result<()> {
    let mut signals =
        Signals::new([SIGINT, SIGTERM]).context("installing the SIGINT/SIGTERM handler")?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            if let Some(signo) = signals.forever().next() {
                let removed = rcv_est::io::output::interrupt(signo);
                let name = if signo == SIGINT { "SIGINT" } else { "SIGTERM" };
                eprintln!(
                    "rcv-est: interrupted by {name}; {} partial output file(s) removed",
                    removed.len()
                );
                std::process::exit(exit_code(signo));
            }
        })
        .context("starting the signal thread")?;
    Ok(())
}
