//! Progress on the terminal: an indicatif bar on a TTY, plain lines every few seconds otherwise.

use std::time::{Duration, Instant};

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// Nothing.
    Quiet,
    /// An indicatif bar on a TTY, plain periodic lines otherwise.
    Auto,
}

/// Progress: an indicatif bar on a terminal, plain lines every few seconds otherwise.
pub(crate) struct ProgressShow {
    bar: Option<indicatif::ProgressBar>,
    plain: Option<std::sync::Mutex<(Instant, Instant)>>,
    total: u64,
}

impl ProgressShow {
    pub(crate) fn new(mode: Progress, total: u64) -> Self {
        use std::io::IsTerminal;
        if mode == Progress::Quiet {
            return ProgressShow { bar: None, plain: None, total };
        }
        if std::io::stderr().is_terminal() {
            let bar = indicatif::ProgressBar::new(total);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:40.cyan/blue} {pos}/{len} runs  {rate}  ETA {eta}  {msg}")
                    .expect("valid template")
                    .with_key("rate", |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{:.0} runs/s", state.per_sec());
                    }),
            );
            bar.set_message("failures: 0");
            ProgressShow { bar: Some(bar), plain: None, total }
        } else {
            let now = Instant::now();
            ProgressShow { bar: None, plain: Some(std::sync::Mutex::new((now, now))), total }
        }
    }

    pub(crate) fn update(&self, done: u64, failures: u64) {
        if let Some(bar) = &self.bar {
            bar.set_position(done);
            if failures > 0 {
                bar.set_message(format!("failures: {failures}"));
            }
        } else if let Some(m) = &self.plain {
            if let Ok(mut g) = m.try_lock() {
                let (start, last) = *g;
                if last.elapsed() >= Duration::from_secs(5) {
                    g.1 = Instant::now();
                    let el = start.elapsed().as_secs_f64();
                    let rate = done as f64 / el.max(1e-9);
                    let eta = (self.total.saturating_sub(done)) as f64 / rate.max(1e-9);
                    eprintln!("progress: {done}/{} runs, {rate:.0} runs/s, ETA {eta:.0} s, failures: {failures}", self.total);
                }
            }
        }
    }

    pub(crate) fn finish(&self, done: u64, failures: u64) {
        if let Some(bar) = &self.bar {
            bar.set_position(done);
            bar.finish_with_message(format!("failures: {failures}"));
        }
    }
}

