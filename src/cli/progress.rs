//! Progress on stderr (indicatif): shown only when stderr is a terminal and
//! the user did not ask for quiet (`-q`). The library knows nothing of
//! indicatif: it reports progress through plain callbacks (a fraction done,
//! or a count), which the commands turn into these bars.
use std::sync::{Arc, Mutex};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Positions of a [`fraction_bar`]: a fraction f in [0, 1] is drawn at
/// `f × FRACTION_STEPS`.
pub const FRACTION_STEPS: u64 = 1000;

/// How long a single task runs before its spinner appears: shorter runs
/// finish without one.
pub const SPINNER_DELAY: Duration = Duration::from_secs(2);

/// A bar over `len` items, hidden when `hidden` or when stderr is not a terminal.
pub fn bar(len: u64, what: &str, hidden: bool) -> ProgressBar {
    if hidden {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({eta})") {
        pb.set_style(style.progress_chars("=> "));
    }
    pb.set_message(what.to_string());
    pb
}

/// A bar over a fraction done (set it with [`set_fraction`]), shown as a
/// percentage, hidden when `hidden` or when stderr is not a terminal.
pub fn fraction_bar(what: &str, hidden: bool) -> ProgressBar {
    if hidden {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(FRACTION_STEPS);
    if let Ok(style) =
        ProgressStyle::with_template("{msg} [{bar:30}] {percent}% ({elapsed}, eta {eta})")
    {
        pb.set_style(style.progress_chars("=> "));
    }
    pb.set_message(what.to_string());
    pb
}

/// Moves a [`fraction_bar`] to `fraction` (clamped into [0, 1]).
pub fn set_fraction(pb: &ProgressBar, fraction: f64) {
    let f = if fraction.is_finite() {
        fraction.clamp(0.0, 1.0)
    } else {
        0.0
    };
    pb.set_position((f * FRACTION_STEPS as f64).round() as u64);
}

/// A spinner for one long task (one long log, a set of figures), hidden when
/// `hidden` or when stderr is not a terminal.
pub fn spinner(what: &str, hidden: bool) -> ProgressBar {
    if hidden {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner();
    if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
        pb.set_style(style);
    }
    pb.set_message(what.to_string());
    pb.enable_steady_tick(Duration::from_millis(120));
    pb
}

/// A spinner that appears only once its task has run [`SPINNER_DELAY`]
/// (a single `fuse` of a short log prints nothing), hidden when `hidden` or
/// when stderr is not a terminal. [`DelayedSpinner::finish`] clears it.
pub struct DelayedSpinner {
    /// The spinner and whether it has finished, under one lock, so that the
    /// timer thread never shows a spinner that has already finished.
    state: Arc<Mutex<(ProgressBar, bool)>>,
}

impl DelayedSpinner {
    pub fn new(what: &str, hidden: bool) -> DelayedSpinner {
        let pb = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
        if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
            pb.set_style(style);
        }
        pb.set_message(what.to_string());
        let state = Arc::new(Mutex::new((pb, false)));
        if !hidden {
            let weak = Arc::downgrade(&state);
            std::thread::spawn(move || {
                std::thread::sleep(SPINNER_DELAY);
                let Some(state) = weak.upgrade() else { return };
                let Ok(guard) = state.lock() else { return };
                let (pb, finished) = &*guard;
                if !*finished {
                    // `stderr()` draws nothing when stderr is not a terminal.
                    pb.set_draw_target(ProgressDrawTarget::stderr());
                    pb.enable_steady_tick(Duration::from_millis(120));
                }
            });
        }
        DelayedSpinner { state }
    }

    /// Stops the spinner and clears its line (if it was shown).
    pub fn finish(&self) {
        if let Ok(mut guard) = self.state.lock() {
            guard.1 = true;
            guard.0.finish_and_clear();
        }
    }
}

impl Drop for DelayedSpinner {
    fn drop(&mut self) {
        self.finish();
    }
}
