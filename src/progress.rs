//! Progress on stderr for the steps that can take over a second (reading and
//! validating a large mesh, building a path's view-independent data, the
//! reference's rows, each bench or sweep configuration). A step shows a spinner
//! only once it has run for a second, and nothing is drawn when the output is
//! not a terminal or when `--json` asked for quiet (`hide`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

static HIDDEN: AtomicBool = AtomicBool::new(false);

/// Hides all progress (`--json`: stderr carries the human text only).
pub fn hide(hidden: bool) {
    HIDDEN.store(hidden, Ordering::Relaxed);
}

pub fn hidden() -> bool {
    HIDDEN.load(Ordering::Relaxed)
}

/// How long a step runs before it is shown.
pub const SHOW_AFTER: Duration = Duration::from_secs(1);

/// A step in progress; dropping it ends it (and clears its line).
pub struct Step {
    bar: indicatif::ProgressBar,
    done: Arc<AtomicBool>,
    shown: Arc<AtomicBool>,
}

impl Step {
    /// Whether the step has been shown (it ran past [`SHOW_AFTER`], not hidden).
    pub fn shown(&self) -> bool {
        self.shown.load(Ordering::Relaxed)
    }
}

/// Starts a step labelled `what` ("reading bluntfinxyz.bin").
pub fn step(what: &str) -> Step {
    let bar =
        indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::hidden());
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {msg} ({elapsed})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    bar.set_message(what.to_string());
    let done = Arc::new(AtomicBool::new(false));
    let shown = Arc::new(AtomicBool::new(false));
    if !hidden() {
        let (bar, done, shown) = (bar.clone(), done.clone(), shown.clone());
        std::thread::spawn(move || {
            std::thread::sleep(SHOW_AFTER);
            if !done.load(Ordering::Relaxed) && !hidden() {
                bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                bar.enable_steady_tick(Duration::from_millis(120));
                shown.store(true, Ordering::Relaxed);
            }
        });
    }
    Step { bar, done, shown }
}

impl Drop for Step {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Relaxed);
        self.bar.finish_and_clear();
    }
}

/// A bar of `total` items on stderr, unless hidden.
pub fn bar(total: u64, template: &str) -> indicatif::ProgressBar {
    let target = if hidden() {
        indicatif::ProgressDrawTarget::hidden()
    } else {
        indicatif::ProgressDrawTarget::stderr()
    };
    let bar = indicatif::ProgressBar::with_draw_target(Some(total), target);
    bar.set_style(
        indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_shows_after_a_second_unless_hidden() {
        let quick = step("quick");
        assert!(!quick.shown());
        drop(quick);
        let slow = step("slow");
        std::thread::sleep(SHOW_AFTER + Duration::from_millis(400));
        assert!(slow.shown(), "a step past a second is shown");
        drop(slow);
        hide(true);
        let quiet = step("quiet");
        std::thread::sleep(SHOW_AFTER + Duration::from_millis(400));
        assert!(!quiet.shown(), "--json hides progress");
        hide(false);
    }
}
