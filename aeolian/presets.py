"""Measured numerical presets of a DEM scene: ``preset: fast | accurate`` in a scene file.

A preset is a set of dotted-key overrides (the keys of :meth:`aeolian.scene.Scene.with_overrides`) applied to the
scene before validation: in a scene file, the preset's keys win over the file's values; with
``with_overrides(["preset=fast", "time.dt=..."])`` assignments after the preset win over it.
The choices and their measured error and cost are in docs/presets.md and BENCHMARKS.md (the splash:
``benchmarks/bench_accuracy.py``; Q and the bed of long runs: ``benchmarks/bench_presets.py``).
"""

from __future__ import annotations

import yaml

# First dt / t_c at which the stability map (benchmarks/bench_stability.py) found a run that gains energy or blows
# up: a settled bed hit at impact speeds v = 1..100 (hops from s ~ 2 to s ~ 1e6), t_c = 0.01-0.1, lowest over the
# runs of the map. Hooke: 0.35 at v = 100 with a tangential dashpot, 0.4 at v <= 50 without one (at v = 100 and
# t_c = 0.03 the grains then tunnel through the bed at any step: the overlap v t_c / pi ~ 1 d, the contact is too
# soft for the impact); Hertz, with its dashpot calibrated to e: 0.15 at v = 100 (its contacts shorten as v^(-1/5)).
# The scene validator rejects dt > t_c/MIN_STEPS_PER_CONTACT, half the lowest of these or less
# (tests/test_stability_validator.py).
MEASURED_UNSTABLE_DT_OVER_TC = {"hooke": 0.35, "hertz": 0.15}
MIN_STEPS_PER_CONTACT = {"hooke": 10, "hertz": 15}
# `time.dt: auto` is t_c/DEFAULT_STEPS_PER_CONTACT and the validator warns above it: the coarsest step of the accuracy
# table (benchmarks/bench_accuracy.py) at which the restitution a run averages over many contacts (the phase mean of
# the normal and the tangential rebound's step error, largest over t_c = 0.01-0.05, both laws and both engines) stays
# within STEP_ERROR_TOLERANCE (tests/test_stability_validator.py reads the table)
STEP_ERROR_TOLERANCE = 0.05
DEFAULT_STEPS_PER_CONTACT = 20

PRESETS: dict[str, list[str]] = {
    # the default contacts (t_c = 0.03) at half the steps per contact: the splash error of the step alone stays within
    # STEP_ERROR_TOLERANCE (benchmarks/results/accuracy.md), the averaged restitution does not (the validator warns);
    # its error in Q and the bed of long runs, and its cost: docs/presets.md
    "fast": ["contact.t_c=0.03", f"time.dt={0.03 / 10!r}"],
    # stiff contacts (the splash study's stiffest t_c) at the recommended step: the reference of the preset study
    "accurate": ["contact.t_c=0.01", "time.dt=auto"],
}


def apply(data: dict, name) -> dict:
    """Set the overrides of preset `name` in the scene mapping `data` (in place; sections created if missing)."""
    if name is None:
        return data
    if name not in PRESETS:
        raise ValueError(f"scene key 'preset' = {name!r}: use null or one of {sorted(PRESETS)}")
    for item in PRESETS[name]:
        key, value = item.split("=", 1)
        *sections, leaf = key.split(".")
        node = data
        for s in sections:
            node = node.setdefault(s, {})
        node[leaf] = yaml.safe_load(value)
    return data
