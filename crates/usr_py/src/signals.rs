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

/// Call `run(CHUNK)` (steps for at most a chunk of wall time; returns the steps taken and whether
/// the loop is done) with the GIL released until it is done, checking for signals in between.
/// Returns the total number of steps.
pub fn chunked<E: Send>(
    py: Python<'_>,
    mut run: impl FnMut(Duration) -> Result<(u64, bool), E> + Send,
    map: impl Fn(E) -> PyErr,
) -> PyResult<u64> {
    let mut n = 0u64;
    loop {
        let (taken, done) = py.detach(|| run(CHUNK)).map_err(&map)?;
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
    chunked(
        py,
        |budget| -> Result<(u64, bool), VpmError> {
            let start = Instant::now();
            let mut n = 0;
            while start.elapsed() < budget {
                if f.step_towards(t_end)?.is_none() {
                    return Ok((n, true));
                }
                n += 1;
            }
            Ok((n, false))
        },
        err,
    )
}
