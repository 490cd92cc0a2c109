//! Long loops in Rust stay interruptible: they run in chunks of bounded wall time with the GIL
//! released, and Python's signal handlers run between chunks (`Python::check_signals`), so
//! Ctrl-C raises `KeyboardInterrupt` within a chunk. Splitting a loop into chunks does not change
//! its steps.

use std::time::{Duration, Instant};

use pyo3::prelude::*;

use crate::convert::vpm as err;
use vpm_core::{Flow, VpmError};

/// Wall time of one chunk before the signal handlers run.
pub const CHUNK: Duration = Duration::from_millis(200);

/// Run `step` (one step; `Ok(false)` once the loop is done) repeatedly with the GIL released,
/// checking for signals every [`CHUNK`] of wall time. Returns the number of steps that returned
/// `Ok(true)`.
pub fn run_in_chunks<E: Send>(
    py: Python<'_>,
    mut step: impl FnMut() -> Result<bool, E> + Send,
    map: impl Fn(E) -> PyErr,
) -> PyResult<u64> {
    let mut n = 0u64;
    loop {
        let (taken, done) = py
            .detach(|| {
                let t0 = Instant::now();
                let mut taken = 0u64;
                while t0.elapsed() < CHUNK {
                    if !step()? {
                        return Ok((taken, true));
                    }
                    taken += 1;
                }
                Ok((taken, false))
            })
            .map_err(&map)?;
        n += taken;
        if done {
            return Ok(n);
        }
        py.check_signals()?;
    }
}

/// [`Flow::advance`] in interruptible chunks (the same steps).
pub fn advance_in_chunks<F: Flow>(py: Python<'_>, f: &mut F, t_end: f64) -> PyResult<u64> {
    f.check_target(t_end).map_err(err)?;
    run_in_chunks(
        py,
        || -> Result<bool, VpmError> { Ok(f.step_towards(t_end)?.is_some()) },
        err,
    )
}
