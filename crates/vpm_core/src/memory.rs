//! Memory needed by a [`crate::FluidSolver`] and memory available on this machine, so that an
//! oversized grid is refused with a message instead of aborting the process inside an allocation.

use crate::error::VpmError;
use crate::grid::Grid;
use crate::poisson::Boundary;

/// Fallback when the available memory cannot be read (no `/proc/meminfo`): 32 GiB.
pub const FALLBACK_AVAILABLE: u64 = 32 << 30;

/// Peak bytes a solver on `grid` allocates in `FluidSolver::new` (f64 = 8 B, complex = 16 B),
/// per cell `nx·ny`:
///
/// * workspace: 9 fields (ω, ω̃, u, v, Δu, Δv, χ, u_s, v_s) + ψ with ghost layer ≈ 80 B;
/// * free-space Poisson (padded `2nx × 2ny`, eq. 51): multiplier 16 B, row spectra 2×16 B kept;
///   while it is built, the padded Green's function (32 B) and two full padded spectra (2×32 B);
/// * periodic Poisson: multiplier 4 B and row spectra 2×8 B, no transient.
///
/// The Poisson transient is freed before the workspace is allocated, so the peak is
/// `kept + max(transient, workspace)`: 160 B per cell in free space, 100 B periodic.
pub fn solver_bytes(grid: &Grid, boundary: Boundary) -> u64 {
    let cells = grid.nx as u64 * grid.ny as u64;
    let ext = (grid.nx as u64 + 2) * (grid.ny as u64 + 2);
    let workspace = 9 * 8 * cells + 8 * ext;
    let (kept, transient) = match boundary {
        Boundary::FreeSpace => (48 * cells, 96 * cells),
        Boundary::Periodic => (20 * cells, 0),
    };
    kept + transient.max(workspace)
}

/// Memory available to this process (bytes): `MemAvailable` of `/proc/meminfo`, lowered to the
/// cgroup v2 limit (`memory.max − memory.current`) when one is set; [`FALLBACK_AVAILABLE`] when
/// neither can be read.
pub fn available_bytes() -> u64 {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<u64>().ok())
            .map(|kb| kb.saturating_mul(1024))
    });
    let read = |p: &str| {
        std::fs::read_to_string(p)
            .ok()
            .and_then(|s| s.trim().parse::<u64>().ok())
    };
    let cgroup = match (
        read("/sys/fs/cgroup/memory.max"),
        read("/sys/fs/cgroup/memory.current"),
    ) {
        (Some(max), Some(cur)) => Some(max.saturating_sub(cur)),
        _ => None,
    };
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => a.min(b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => FALLBACK_AVAILABLE,
    }
}

/// `Err(OutOfMemory)` if a solver on `grid` needs more than `available` bytes.
pub fn check_fits(grid: &Grid, boundary: Boundary, available: u64) -> Result<(), VpmError> {
    let needed = solver_bytes(grid, boundary);
    if needed <= available {
        Ok(())
    } else {
        Err(VpmError::OutOfMemory {
            nx: grid.nx,
            ny: grid.ny,
            needed,
            available,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn largest_grid_needs_tens_of_gigabytes_and_is_refused_with_sizes_in_the_message() {
        let g = Grid::new(16384, 16384, 1.0, 1.0, (0.0, 0.0)).unwrap();
        let b = solver_bytes(&g, Boundary::FreeSpace);
        assert!((30e9..50e9).contains(&(b as f64)), "{b}");
        let e = check_fits(&g, Boundary::FreeSpace, 20_000_000_000).unwrap_err();
        let m = e.to_string();
        assert!(m.contains("16384×16384") && m.contains("GB"), "{m}");
        assert!(m.contains("20.0 GB available"), "{m}");
        let small = Grid::new(64, 64, 1.0, 1.0, (0.0, 0.0)).unwrap();
        assert!(check_fits(&small, Boundary::FreeSpace, 1 << 30).is_ok());
        assert!(available_bytes() > 0);
    }
}
