//! Progress bars on stderr (indicatif): shown only when stderr is a terminal
//! and the user did not ask for quiet.
use indicatif::{ProgressBar, ProgressStyle};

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
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    pb
}
