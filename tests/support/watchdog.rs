//! A watchdog for tests that could hang: the work runs on its own thread, and a hang or a
//! panic becomes a test failure naming the input instead of a stuck CI job.

/// Runs `work` on its own thread; fails the test if it panics or does not finish within
/// `secs` seconds (the stuck thread is left behind and dies with the test process). `what`
/// names the input in the failure message.
pub fn within<T: Send + 'static>(
    what: &str,
    secs: u64,
    work: impl FnOnce() -> T + Send + 'static,
) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(std::panic::catch_unwind(std::panic::AssertUnwindSafe(work)));
    });
    match rx.recv_timeout(std::time::Duration::from_secs(secs)) {
        Ok(Ok(v)) => v,
        Ok(Err(_)) => panic!("robc panicked on {what}"),
        Err(_) => panic!("no answer within {secs} s on {what}"),
    }
}
