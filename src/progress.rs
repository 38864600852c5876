//! Progress of a long run on a terminal: one spinner line on stderr naming the
//! stage at work and the time so far, cleared when the run ends. Nothing is drawn
//! when stderr is not a terminal (a pipe, a log file, a test), nor when disabled.
use std::time::Duration;

/// A spinner on stderr (see the module doc). Dropping it clears its line.
#[derive(Debug)]
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    /// A spinner titled `what` (e.g. the command and the input's file name), drawn
    /// only when `enabled` and stderr is a terminal.
    pub fn new(enabled: bool, what: &str) -> Self {
        if !enabled {
            return Progress { bar: None };
        }
        let bar = indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::stderr());
        if bar.is_hidden() {
            return Progress { bar: None };
        }
        let style =
            indicatif::ProgressStyle::with_template("{spinner} {prefix}: {msg} [{elapsed}]").unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner());
        bar.set_style(style);
        bar.set_prefix(what.to_string());
        bar.enable_steady_tick(Duration::from_millis(120));
        Progress { bar: Some(bar) }
    }

    /// A progress that draws nothing.
    pub fn hidden() -> Self {
        Progress { bar: None }
    }

    /// Names the stage now at work.
    pub fn stage(&self, what: &str) {
        if let Some(b) = &self.bar {
            b.set_message(what.to_string());
        }
    }

    /// Whether anything is drawn.
    pub fn is_drawn(&self) -> bool {
        self.bar.is_some()
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}
