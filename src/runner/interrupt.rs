//! Ctrl-C and SIGTERM: the first one asks the running command to stop at the next safe point
//! (`run`: after the chunk in flight, whose part is written, the temporary directory removed,
//! and the summary says how many runs are saved and how to resume; `analyze`: before anything
//! is written); either exits 130 with a message. The binary installs the handlers first thing in
//! `main`, so a signal during validation, thread-pool start or the start of an extension is
//! caught too. The handler is one-shot, so a second Ctrl-C ends the process at once.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Install the one-shot handlers for SIGINT and SIGTERM (idempotent), then unblock both
/// signals: one sent before the handler was in place and held blocked by the parent's signal
/// mask (which a child inherits) is delivered to the handler now.
pub fn install() {
    // SAFETY: the handler only stores to an atomic (async-signal-safe); SA_RESETHAND restores
    // the default action after the first signal. sigprocmask only changes this thread's mask
    // (the main thread's, before any other thread starts, when called from `main`).
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_signal as *const () as usize;
        sa.sa_flags = libc::SA_RESETHAND;
        libc::sigemptyset(&mut sa.sa_mask);
        if !REQUESTED.load(Ordering::SeqCst) {
            libc::sigaction(libc::SIGINT, &sa, std::ptr::null_mut());
            libc::sigaction(libc::SIGTERM, &sa, std::ptr::null_mut());
        }
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
    }
}

/// Whether a stop was asked for.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// `text` as one word for a POSIX shell: unchanged when it has only safe characters, else in
/// single quotes (a `'` inside written as `'\''`), so a printed command can be pasted as is.
pub fn shell_quote(text: &str) -> String {
    let safe = !text.is_empty() && text.chars().all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@%".contains(c));
    if safe {
        text.to_string()
    } else {
        format!("'{}'", text.replace('\'', r"'\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::shell_quote;

    #[test]
    fn quoted_words_survive_a_shell() {
        for word in ["plain/path.toml", "with space/a b.toml", "it's", "$HOME `x` \"q\"", "", "a'b'c", "--out"] {
            let quoted = shell_quote(word);
            let out = std::process::Command::new("sh").arg("-c").arg(format!("printf %s {quoted}")).output().unwrap();
            assert_eq!(String::from_utf8(out.stdout).unwrap(), word, "{quoted}");
        }
        assert_eq!(shell_quote("sweeps/paper.toml"), "sweeps/paper.toml");
    }
}
