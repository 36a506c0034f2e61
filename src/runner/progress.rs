//! Progress on the terminal: an indicatif bar on a TTY, plain lines every few seconds otherwise.
//! The count is of runs SAVED (their part file is in place), so an interruption loses nothing
//! the bar has shown; its total is the rows this invocation writes (during an extension, the
//! runs computed and those carried over from the earlier plan, both counted when saved); the rate is an exponentially weighted average, so it settles quickly. A
//! line fits 80 columns.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// Nothing.
    Quiet,
    /// An indicatif bar on a TTY, plain periodic lines otherwise.
    Auto,
}

/// The rate estimate: an exponentially weighted average of the saving rate.
struct Rate {
    last: Instant,
    last_saved: u64,
    rate: f64,
    printed: Instant,
}

/// Progress of one `run`.
pub(crate) struct ProgressShow {
    mode: Progress,
    bar: Option<indicatif::ProgressBar>,
    total: u64,
    failures: AtomicU64,
    rate: Mutex<Rate>,
}

/// Weight of the newest interval in the rate average.
const ALPHA: f64 = 0.3;

fn eta_text(s: f64) -> String {
    if !s.is_finite() {
        "-".into()
    } else if s < 60.0 {
        format!("{s:.0}s")
    } else if s < 3600.0 {
        format!("{}m{:02}s", (s / 60.0) as u64, (s % 60.0) as u64)
    } else {
        format!("{}h{:02}m", (s / 3600.0) as u64, ((s % 3600.0) / 60.0) as u64)
    }
}

impl ProgressShow {
    pub(crate) fn new(mode: Progress, total: u64) -> Self {
        use std::io::IsTerminal;
        let now = Instant::now();
        let rate = Mutex::new(Rate { last: now, last_saved: 0, rate: f64::NAN, printed: now });
        let bar = (mode == Progress::Auto && std::io::stderr().is_terminal()).then(|| {
            let bar = indicatif::ProgressBar::new(total);
            bar.set_style(indicatif::ProgressStyle::with_template("{bar:20} {pos}/{len} saved  {msg}").expect("valid template"));
            bar
        });
        ProgressShow { mode, bar, total, failures: AtomicU64::new(0), rate }
    }

    /// A run failed (counted when computed).
    pub(crate) fn failed(&self, n: u64) {
        self.failures.fetch_add(n, Ordering::Relaxed);
    }

    /// Failures so far.
    pub(crate) fn failures(&self) -> u64 {
        self.failures.load(Ordering::Relaxed)
    }

    /// `saved` runs of this process are in part files now.
    pub(crate) fn saved(&self, saved: u64) {
        if self.mode == Progress::Quiet {
            return;
        }
        let Ok(mut r) = self.rate.lock() else { return };
        let now = Instant::now();
        let dt = now.duration_since(r.last).as_secs_f64();
        if dt > 0.0 {
            let inst = (saved - r.last_saved) as f64 / dt;
            r.rate = if r.rate.is_nan() { inst } else { ALPHA * inst + (1.0 - ALPHA) * r.rate };
            r.last = now;
            r.last_saved = saved;
        }
        let eta = self.total.saturating_sub(saved) as f64 / r.rate;
        let msg = format!("{:.0} runs/s  ETA {}  failures {}", r.rate, eta_text(eta), self.failures());
        if let Some(bar) = &self.bar {
            bar.set_position(saved);
            bar.set_message(msg);
        } else if now.duration_since(r.printed) >= Duration::from_secs(5) {
            r.printed = now;
            eprintln!("progress: {saved}/{} saved  {msg}", self.total);
        }
    }

    /// The last state: the bar's final position, or (without a TTY) one last line, so a log
    /// always ends with the count this invocation saved.
    pub(crate) fn finish(&self, saved: u64) {
        if let Some(bar) = &self.bar {
            bar.set_position(saved);
            bar.finish_with_message(format!("failures {}", self.failures()));
        } else if self.mode == Progress::Auto {
            eprintln!("progress: {saved}/{} saved  failures {}", self.total, self.failures());
        }
    }
}
