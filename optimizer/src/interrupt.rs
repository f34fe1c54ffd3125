//! What Ctrl-C (SIGINT) and a scheduler's SIGTERM (Slurm's `scancel`, its time limit) do during a
//! long run: one message saying what is stored and how to go on, then the exit status of a
//! process killed by that signal (128 + its number: 130, 143).
//!
//! The signals are blocked and taken by a watcher thread with `sigwait`, so the message is built
//! in ordinary code (it reads files, allocates), which a signal handler could not do safely.

/// From now on, SIGINT and SIGTERM print `report()` to standard error and exit 128 + signal.
/// Call it before the run starts its threads: the mask is per thread and inherited, so a thread
/// started earlier would still take the signal's default action (a silent exit).
pub fn on_interrupt(report: impl Fn() -> String + Send + 'static) -> std::io::Result<()> {
    // SAFETY: sigset_t is plain data that sigemptyset initializes; pthread_sigmask and sigwait
    // get valid pointers to it, and the set is copied into the watcher thread.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        let rc = libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        if rc != 0 {
            return Err(std::io::Error::from_raw_os_error(rc));
        }
        std::thread::Builder::new()
            .name("interrupt".into())
            .spawn(move || loop {
                let mut signal = 0;
                if libc::sigwait(&set, &mut signal) == 0 {
                    eprintln!("{}", report());
                    std::process::exit(128 + signal);
                }
            })?;
    }
    Ok(())
}
