//! What the tool puts out while it runs: every file it writes goes through [`write_atomically`], so
//! a reader (or a killed run) never sees half a file; every progress bar comes from
//! [`progress_bar`] or [`progress_spinner`], which draw a bar on a terminal and plain log lines
//! when standard error is a file or a pipe (Slurm, nohup), so a log shows the run's progress.
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("stage-files-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! stage_files::write_atomically(&dir.join("a.json"), b"{}")?;
//! assert_eq!(std::fs::read(dir.join("a.json"))?, b"{}");
//! // A missing folder is named, and nothing is created.
//! let err = stage_files::write_atomically(&dir.join("nodir/b.json"), b"{}").unwrap_err();
//! assert!(err.to_string().contains("nodir"), "{err}");
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Why an output file could not be written; the I/O error is its source.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The folder the file goes into does not exist (it is not created: a mistyped folder name
    /// should not grow a new tree).
    #[error("cannot write {}: the folder {} does not exist (create it first, or choose another path)", path.display(), folder.display())]
    MissingFolder { path: PathBuf, folder: PathBuf },
    /// The path the file goes into has a file where a folder should be.
    #[error("cannot write {}: {} is a file, not a folder", path.display(), folder.display())]
    NotAFolder { path: PathBuf, folder: PathBuf },
    /// Writing the temporary file next to the destination failed.
    #[error("writing {}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Renaming the written temporary file onto the destination failed.
    #[error("renaming {} to {}", from.display(), to.display())]
    Rename {
        from: PathBuf,
        to: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Writes `bytes` to `path` atomically (temporary file + rename).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    check_folder(path)?;
    let temporary = sibling_temporary(path);
    let result = std::fs::write(&temporary, bytes)
        .map_err(|source| Error::Write {
            path: temporary.clone(),
            source,
        })
        .and_then(|()| {
            std::fs::rename(&temporary, path).map_err(|source| Error::Rename {
                from: temporary.clone(),
                to: path.to_path_buf(),
                source,
            })
        });
    if result.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    result
}

/// Checks that the folder `path` goes into exists (the current folder for a bare file name), so
/// the error names the folder rather than a temporary file that could not be created.
pub fn check_folder(path: &Path) -> Result<()> {
    let Some(folder) = path.parent().filter(|f| !f.as_os_str().is_empty()) else {
        return Ok(());
    };
    match std::fs::metadata(folder) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(Error::NotAFolder {
            path: path.to_path_buf(),
            folder: folder.to_path_buf(),
        }),
        // Anything else (no permission to look, ...) is left to the write to report.
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Ok(()),
        Err(_) => Err(Error::MissingFolder {
            path: path.to_path_buf(),
            folder: folder.to_path_buf(),
        }),
    }
}

/// A temporary name next to `path` (same directory, so the final rename is atomic).
pub fn sibling_temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(
        ".{name}.tmp-{}-{}",
        std::process::id(),
        unique_counter()
    ))
}

/// A process-wide counter that makes temporary names unique within this process.
pub fn unique_counter() -> u64 {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    COUNTER.fetch_add(1, Ordering::Relaxed)
}

/// Whether standard error is a terminal (progress is drawn as a bar) or a file or pipe
/// (progress is written as log lines).
pub fn stderr_is_terminal() -> bool {
    std::io::stderr().is_terminal()
}

/// The least time between two progress lines in a log (a bar on a terminal redraws freely).
pub const LOG_LINE_INTERVAL: Duration = Duration::from_secs(2);

/// A progress bar of `len` steps on standard error drawn with the indicatif `template`, or a
/// hidden one when not `visible` (so callers update it unconditionally). When standard error is
/// not a terminal, the bar becomes log lines: the template without its bar and spinner, at most
/// one line per [`LOG_LINE_INTERVAL`], the last state always written.
pub fn progress_bar(visible: bool, len: usize, template: &str) -> indicatif::ProgressBar {
    if !visible {
        return indicatif::ProgressBar::hidden();
    }
    if !stderr_is_terminal() {
        return log_lines_bar(Some(len as u64), &plain_template(template), "");
    }
    let bar = indicatif::ProgressBar::new(len as u64);
    // Every template is a literal of this workspace; a bad one would only lose the styling.
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style);
    }
    bar
}

/// A spinner named `prefix` showing its message (e.g. an optimizer's evaluations), or a hidden
/// one when not `visible`; log lines `prefix: message` when standard error is not a terminal
/// (see [`progress_bar`]).
pub fn progress_spinner(visible: bool, prefix: &str) -> indicatif::ProgressBar {
    if !visible {
        return indicatif::ProgressBar::hidden();
    }
    if !stderr_is_terminal() {
        return log_lines_bar(None, "{prefix}: {msg}", prefix);
    }
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_prefix(prefix.to_string());
    bar
}

/// A bar that writes what it would draw (with `template`) as lines to standard error.
fn log_lines_bar(len: Option<u64>, template: &str, prefix: &str) -> indicatif::ProgressBar {
    let log = LogLines::new(LOG_LINE_INTERVAL, Box::new(std::io::stderr()));
    log_bar_on(log, len, template, prefix)
}

/// A bar drawing into `log`: styled and named while still hidden (those updates draw, and a
/// line without its message is noise), then connected.
fn log_bar_on(
    log: LogLines,
    len: Option<u64>,
    template: &str,
    prefix: &str,
) -> indicatif::ProgressBar {
    let bar =
        indicatif::ProgressBar::with_draw_target(len, indicatif::ProgressDrawTarget::hidden());
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style);
    }
    bar.set_prefix(prefix.to_string());
    // A high refresh rate lets every update reach the log writer, which does its own pacing.
    bar.set_draw_target(indicatif::ProgressDrawTarget::term_like_with_hz(
        Box::new(log),
        100,
    ));
    bar
}

/// `template` without the parts that only make sense redrawn in place (`{bar}`, `{wide_bar}`,
/// `{spinner}`, with any style), the spaces they leave collapsed.
pub fn plain_template(template: &str) -> String {
    let mut out = String::new();
    let mut rest = template;
    while let Some(open) = rest.find('{') {
        let Some(close) = rest[open..].find('}') else {
            break;
        };
        let key = &rest[open + 1..open + close];
        let name = key.split(':').next().unwrap_or_default();
        out.push_str(&rest[..open]);
        if !matches!(name, "bar" | "wide_bar" | "spinner") {
            out.push_str(&rest[open..=open + close]);
        }
        rest = &rest[open + close + 1..];
    }
    out.push_str(rest);
    out.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The draw target of a bar in a log: indicatif "draws" each state as clear + write + flush; the
/// flushed text becomes one line when it differs from the last line written and the interval has
/// passed since; a state held back is written when the bar goes away.
struct LogLines {
    min_interval: Duration,
    state: Mutex<LogState>,
}

struct LogState {
    out: Box<dyn std::io::Write + Send>,
    /// The state being drawn.
    drawing: String,
    /// The last line written, and when.
    written: Option<(String, Instant)>,
    /// A newer state not yet written (held back by the interval).
    held: Option<String>,
}

impl std::fmt::Debug for LogLines {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LogLines")
            .field("min_interval", &self.min_interval)
            .finish_non_exhaustive()
    }
}

impl LogLines {
    fn new(min_interval: Duration, out: Box<dyn std::io::Write + Send>) -> Self {
        LogLines {
            min_interval,
            state: Mutex::new(LogState {
                out,
                drawing: String::new(),
                written: None,
                held: None,
            }),
        }
    }

    fn state(&self) -> std::sync::MutexGuard<'_, LogState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl LogState {
    fn offer(&mut self, line: String, min_interval: Duration) -> std::io::Result<()> {
        if line.is_empty() || self.written.as_ref().is_some_and(|(w, _)| *w == line) {
            return Ok(());
        }
        let due = self
            .written
            .as_ref()
            .is_none_or(|(_, at)| at.elapsed() >= min_interval);
        if due {
            self.write(line)
        } else {
            self.held = Some(line);
            Ok(())
        }
    }

    fn write(&mut self, line: String) -> std::io::Result<()> {
        self.held = None;
        writeln!(self.out, "{line}")?;
        self.out.flush()?;
        self.written = Some((line, Instant::now()));
        Ok(())
    }
}

impl indicatif::TermLike for LogLines {
    fn width(&self) -> u16 {
        // Wide enough that indicatif never wraps a line; the padding it adds is trimmed.
        1000
    }

    fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }

    fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }

    fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }

    fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }

    fn write_line(&self, s: &str) -> std::io::Result<()> {
        self.state().drawing.push_str(s);
        self.flush()
    }

    fn write_str(&self, s: &str) -> std::io::Result<()> {
        self.state().drawing.push_str(s);
        Ok(())
    }

    fn clear_line(&self) -> std::io::Result<()> {
        self.state().drawing.clear();
        Ok(())
    }

    fn flush(&self) -> std::io::Result<()> {
        let mut state = self.state();
        let line = std::mem::take(&mut state.drawing).trim().to_string();
        state.offer(line, self.min_interval)
    }
}

impl Drop for LogLines {
    fn drop(&mut self) {
        let mut state = self.state();
        if let Some(line) = state.held.take() {
            let _ = state.write(line);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    /// A writer whose bytes the test reads back.
    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);

    impl std::io::Write for Shared {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    fn log_bar(interval: Duration, out: &Shared) -> indicatif::ProgressBar {
        let log = LogLines::new(interval, Box::new(out.clone()));
        log_bar_on(log, None, "{prefix}: {msg}", "slp")
    }

    fn text(out: &Shared) -> String {
        String::from_utf8(out.0.lock().unwrap().clone()).unwrap()
    }

    #[test]
    fn a_bar_in_a_log_writes_one_line_per_new_state() {
        let out = Shared::default();
        let bar = log_bar(Duration::ZERO, &out);
        for k in 1..=3 {
            bar.set_message(format!("eval {k}"));
            // indicatif paces draws itself; 20 ms keeps every update above its limit.
            std::thread::sleep(Duration::from_millis(20));
            bar.tick();
        }
        bar.finish_and_clear();
        drop(bar);
        assert_eq!(text(&out), "slp: eval 1\nslp: eval 2\nslp: eval 3\n");
    }

    #[test]
    fn a_bar_in_a_log_holds_back_lines_within_the_interval_but_writes_the_last() {
        let out = Shared::default();
        let bar = log_bar(Duration::from_secs(3600), &out);
        for k in 1..=3 {
            bar.set_message(format!("eval {k}"));
            std::thread::sleep(Duration::from_millis(20));
            bar.tick();
        }
        bar.finish_and_clear();
        drop(bar);
        assert_eq!(text(&out), "slp: eval 1\nslp: eval 3\n");
    }

    #[test]
    fn plain_template_drops_the_bar_and_the_spinner() {
        assert_eq!(
            plain_template("co-simulation {bar:40} {pos}/{len} steps ({eta} left)"),
            "co-simulation {pos}/{len} steps ({eta} left)"
        );
        assert_eq!(
            plain_template("{spinner:.green} {prefix} {msg}"),
            "{prefix} {msg}"
        );
    }

    #[test]
    fn a_missing_folder_is_named() {
        let dir = std::env::temp_dir().join(format!("stage-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let missing = dir.join("nodir").join("x.csv");
        let err = write_atomically(&missing, b"1").unwrap_err().to_string();
        assert_eq!(
            err,
            format!(
                "cannot write {}: the folder {} does not exist (create it first, or choose \
                 another path)",
                missing.display(),
                dir.join("nodir").display()
            )
        );
        let file = dir.join("plain");
        std::fs::write(&file, b"").unwrap();
        let err = write_atomically(&file.join("x.csv"), b"1")
            .unwrap_err()
            .to_string();
        assert!(err.ends_with("plain is a file, not a folder"), "{err}");
        // A bare file name goes into the current folder, which exists.
        assert!(check_folder(Path::new("x.csv")).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
