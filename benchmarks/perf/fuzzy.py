"""Speed of the fuzzy inference (issue 3), side by side with scikit-fuzzy on the same rule base.

Times, in one run on the same inputs:
- ``FuzzyInference.infer`` for one env step (2 arms x 2 gains x 3 axes = 12 outputs), both modes;
- a batch of 10,000 steps (120,000 outputs), both modes;
- scikit-fuzzy's ``ControlSystemSimulation`` (cache off) on the same sets and Table 1, one output
  per ``compute()``.
Targets (issue 3): one step <= 20 microseconds, and >= 1,000 x faster than scikit-fuzzy per output.
Called by ``bilateral-bench perf``; ``python -m benchmarks.perf.fuzzy`` prints the same report.
"""

from __future__ import annotations

import dataclasses
import gc
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from bilateral_env.layout import ACTION_SIZE
from controllers.fuzzy import DEFUZZIFICATIONS, FuzzyConfig, FuzzyInference

STEP_TARGET_US = 20.0
SPEEDUP_TARGET = 1000.0
_INPUT_SPREAD = 1.2  # inputs uniform on [-1.2, 1.2]: about a sixth of them saturate


def _median_seconds(call: Callable[[], Any], samples: int, calls_per_sample: int = 1) -> float:
    """Median over ``samples`` of the wall time of one call (each sample averages a block of calls)."""
    gc.collect()
    call()  # warm up caches and lazy initialisation
    times = []
    for _ in range(samples):
        start = time.perf_counter()
        for _ in range(calls_per_sample):
            call()
        times.append((time.perf_counter() - start) / calls_per_sample)
    return statistics.median(times)


def _time_inference(inference: FuzzyInference, step: tuple[np.ndarray, np.ndarray],
                    batch: tuple[np.ndarray, np.ndarray], repeats: int, batch_repeats: int) -> dict:
    block = 20
    step_s = _median_seconds(lambda: inference.infer(*step), max(1, repeats // block), block)
    batch_s = _median_seconds(lambda: inference.infer(*batch), batch_repeats)
    return {"step_us": step_s * 1e6, "step_us_per_output": step_s * 1e6 / step[0].size,
            "batch_s": batch_s, "batch_us_per_output": batch_s * 1e6 / batch[0].size}


def _time_skfuzzy(config: FuzzyConfig, e: np.ndarray, ec: np.ndarray) -> dict:
    if e.size == 0:
        return {"missing": "not requested (skfuzzy_evaluations=0)"}
    try:
        from controllers.skfuzzy_crosscheck import build_skfuzzy_simulation, skfuzzy_infer
        simulation = build_skfuzzy_simulation(config)
    except ImportError as err:
        return {"missing": str(err)}
    outputs, times = [], []
    for a, b in zip(e, ec, strict=True):
        start = time.perf_counter()
        outputs.append(float(skfuzzy_infer(simulation, float(a), float(b))))
        times.append(time.perf_counter() - start)
    ours = FuzzyInference(config).infer(e, ec)
    return {"evaluations": len(times), "ms_per_output": statistics.median(times) * 1e3,
            "max_abs_diff_centroid": float(np.max(np.abs(ours - outputs)))}


def run_fuzzy_perf(repeats: int = 2000, batch_steps: int = 10_000, batch_repeats: int = 3,
                   skfuzzy_evaluations: int = 20, config: FuzzyConfig | None = None,
                   seed: int = 0) -> dict:
    """Medians of the timings above, and the per-output speed-up over scikit-fuzzy per mode."""
    config = FuzzyConfig.load() if config is None else config
    rng = np.random.default_rng(seed)
    step = tuple(rng.uniform(-_INPUT_SPREAD, _INPUT_SPREAD, ACTION_SIZE) for _ in range(2))
    batch = tuple(rng.uniform(-_INPUT_SPREAD, _INPUT_SPREAD, (batch_steps, ACTION_SIZE)) for _ in range(2))
    modes = {}
    for mode in DEFUZZIFICATIONS:
        inference = FuzzyInference(dataclasses.replace(config, defuzzification=mode))
        modes[mode] = _time_inference(inference, step, batch, repeats, batch_repeats)
    # scikit-fuzzy last: the garbage it leaves behind slowed later microsecond timings by a third.
    skfuzzy = _time_skfuzzy(dataclasses.replace(config, defuzzification="centroid"),
                            batch[0].ravel()[:skfuzzy_evaluations], batch[1].ravel()[:skfuzzy_evaluations])
    if "ms_per_output" in skfuzzy:
        for timings in modes.values():
            timings["speedup_step"] = skfuzzy["ms_per_output"] * 1e3 / timings["step_us_per_output"]
            timings["speedup_batch"] = skfuzzy["ms_per_output"] * 1e3 / timings["batch_us_per_output"]
    return {"step_outputs": ACTION_SIZE, "batch_steps": batch_steps, "repeats": repeats,
            "centroid_resolution": config.centroid_resolution, "modes": modes, "skfuzzy": skfuzzy,
            "targets": {"step_us": STEP_TARGET_US, "speedup": SPEEDUP_TARGET}}


def format_fuzzy_perf(result: dict) -> str:
    """The result of :func:`run_fuzzy_perf` as a short plain-text report."""
    sk = result["skfuzzy"]
    lines = [f"fuzzy inference: one step = {result['step_outputs']} outputs, batch = "
             f"{result['batch_steps']:,} steps, centroid on {result['centroid_resolution']} points",
             f"{'mode':<18}{'step us':>10}{'us/output':>11}{'batch s':>10}{'us/output':>11}"
             f"{'x skfuzzy step':>16}{'x skfuzzy batch':>17}"]
    for mode, m in result["modes"].items():
        speedups = (f"{m['speedup_step']:>16,.0f}{m['speedup_batch']:>17,.0f}" if "speedup_step" in m
                    else f"{'-':>16}{'-':>17}")
        lines.append(f"{mode:<18}{m['step_us']:>10.2f}{m['step_us_per_output']:>11.3f}"
                     f"{m['batch_s']:>10.3f}{m['batch_us_per_output']:>11.3f}{speedups}")
    if "missing" in sk:
        lines.append(f"scikit-fuzzy: not timed ({sk['missing']})")
    else:
        lines.append(f"scikit-fuzzy ControlSystemSimulation: {sk['ms_per_output']:.1f} ms per output "
                     f"(median of {sk['evaluations']}); centroid differs by at most "
                     f"{sk['max_abs_diff_centroid']:.1e}")
    targets = result["targets"]
    wa = result["modes"]["weighted_average"]
    lines.append(f"targets: step <= {targets['step_us']:.0f} us (weighted_average: "
                 f"{'met' if wa['step_us'] <= targets['step_us'] else 'MISSED'}), speed-up >= "
                 f"{targets['speedup']:,.0f} x per output"
                 + ("" if "speedup_step" not in wa else
                    f" ({'met' if wa['speedup_step'] >= targets['speedup'] else 'MISSED'})"))
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_fuzzy_perf(run_fuzzy_perf()))
