"""Gain tuning of the ideal-case controller: least joint power under the UPAS conditions, on an ensemble.

    space        the design variables (TableI fields, log-scaled bounds) and x ∈ [0, 1]^d ↔ TableI
    ensemble     currents (speed, direction, oscillation) and initial poses, drawn from a seed
    constraints  condition rows of check_gains at chosen margins; the joint-force limit
    cost         J = mean P⁺ + w_ey · mean tail |ey| of a batch of designs in one batched ideal run
    optimise     CMA-ES (cma), journaled and resumable, evaluations on a sweep backend
    pareto       fronts: power vs tail |ey|, power vs smallest certificate margin; the figure
    report       the chosen design against Table I, verified, with command, commit, date, machine
    hifi         the chosen design carried onto the App. D controller of the coupled runs, App. D rows
    coupled      verification in the coupled flow: energy and errors of a run from its physical signals
    cli          ``usr-rs tune``, ``usr-rs tune-hifi``

Optional extra: ``pip install 'usr_rs[tune]'`` (cma). docs/tuning.md.
"""

from __future__ import annotations

from usr_rs.tune.constraints import DEFAULT_MARGINS, required_margins
from usr_rs.tune.cost import CostSettings, evaluate_batch
from usr_rs.tune.ensemble import Ensemble, EnsembleCurrent, EnsembleRanges, sample_ensemble
from usr_rs.tune.optimise import Search, SearchSettings, evaluate, load, tune
from usr_rs.tune.space import VARIABLES, DesignSpace, Variable

__all__ = [
    "DEFAULT_MARGINS",
    "VARIABLES",
    "CostSettings",
    "DesignSpace",
    "Ensemble",
    "EnsembleCurrent",
    "EnsembleRanges",
    "Search",
    "SearchSettings",
    "Variable",
    "evaluate",
    "evaluate_batch",
    "load",
    "required_margins",
    "sample_ensemble",
    "tune",
]
