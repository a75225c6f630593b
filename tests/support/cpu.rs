//! CPU time of the running process, for benchmarks on a shared machine (shared by
//! benches/sim.rs and examples/f16-controller/benches/paper.rs).

/// User + system CPU time of this process (Linux /proc, 10 ms ticks), for figures on a
/// loaded machine where wall time overstates the cost.
pub fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit(')').next()?;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}
