//! Criterion benchmarks of the refinement patch's streamfunction (docs/refinement.md, "Patch
//! Poisson methods") at the coupled runs' production shape: the 512 × 256 coarse grid of the
//! 2 × 1 m domain with the ×2 patch over `TABLEII_BOX` (1.5 × 0.45 m).
//!
//! * `patch_poisson/superposition`: `G∗_f ω_f` (padded fine solve) + `P(ψ_c − G∗_box R ω_f)`
//!   (padded box solve) — what the fine level's Poisson phase costs by default;
//! * `patch_poisson/dirichlet`: the sine-transform Dirichlet solve that replaces both;
//! * `patch_poisson/coarse`: the coarse solve both methods share, for scale;
//! * `patch_poisson/prolong`: the cubic prolongation `P` onto the ghosted fine nodes (inside both);
//! * `patched_step/{superposition,dirichlet}`: the whole patched step of the developed wake.
//!
//! `cargo bench -p vpm_core --bench patch_poisson` (two cores); prefix `RAYON_NUM_THREADS=1` for
//! one. The first line printed names the CPU and the load average the timings were taken under.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::time::Duration;
use vpm_core::fixtures::{developed_wake_patched, vortex_street, TABLEII_BOX};
use vpm_core::patch_dirichlet::{PatchDirichlet, PatchPoisson};
use vpm_core::patch_poisson::OuterStreamfunction;
use vpm_core::PoissonSolver;

/// The CPU model, the thread count and `/proc/loadavg` (the machine line of the table).
fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    format!(
        "{cpu}, {} threads, load average {}",
        vpm_core::par::threads(),
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    )
}

fn bench(c: &mut Criterion) {
    eprintln!("machine: {}", machine());
    let mut group = c.benchmark_group("patch_poisson");
    group
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20);
    let s = developed_wake_patched(512, 256, 2, TABLEII_BOX);
    let patch = s.patch().clone();
    let (cg, fg) = (*patch.coarse(), *patch.fine());
    let wc = vortex_street(&cg);
    let wf = fg.sample(|x, y| (-(x - 0.5).powi(2) / 0.01 - (y - 0.5).powi(2) / 0.01).exp());
    let mut coarse = PoissonSolver::free_space(cg);
    let mut psi_c = vec![0.0; coarse.ext_len()];
    coarse.solve(&wc, &mut psi_c);
    let mut fine = PoissonSolver::free_space(fg);
    let mut outer = OuterStreamfunction::new(patch.clone());
    let mut dirichlet = PatchDirichlet::new(patch.clone());
    let (mut pf, mut po) = (vec![0.0; fine.ext_len()], vec![0.0; fine.ext_len()]);
    eprintln!(
        "coarse {}x{}, fine {}x{}, box {}x{}, Dirichlet unknowns {:?}",
        cg.nx,
        cg.ny,
        fg.nx,
        fg.ny,
        patch.box_grid().nx,
        patch.box_grid().ny,
        dirichlet.unknowns()
    );
    group.bench_function("coarse", |b| b.iter(|| coarse.solve(&wc, &mut psi_c)));
    group.bench_function("superposition", |b| {
        b.iter(|| {
            fine.solve(&wf, &mut pf);
            outer.compute(&psi_c, &wf, &mut po);
        })
    });
    group.bench_function("dirichlet", |b| {
        b.iter(|| dirichlet.compute(&psi_c, &wc, &wf, &mut pf))
    });
    // The cubic prolongation onto every ghosted fine node (one per step in either method).
    let pbox = patch.box_grid().zeros();
    group.bench_function("prolong", |b| {
        b.iter(|| patch.prolong_ext(&pbox, &mut po, false))
    });
    for m in [PatchPoisson::Superposition, PatchPoisson::Dirichlet] {
        let mut s = developed_wake_patched(512, 256, 2, TABLEII_BOX);
        s.set_patch_poisson(m).unwrap();
        group.bench_function(BenchmarkId::new("patched_step", m.name()), |b| {
            b.iter(|| s.step(Some(1e-3)).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
