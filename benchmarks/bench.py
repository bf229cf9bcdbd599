"""Speed of the co-simulation: ``python benchmarks/bench.py [--runs 5] [--json FILE]``.

In one process, on the 8 s tracking scenario with the realistic plant, ``--runs`` rounds in
which every variant runs once in turn (interleaved, so that a load on the machine hits them
alike): the reference engine; the FMU engine in Gauss-Seidel and in Jacobi coupling, each
through the compiled loop (``pneumo_fmu.engines._cosim``) and through the ctypes fallback;
the same reference and Gauss-Seidel runs with the controller's compiled twin switched off in
both engines (the same library code in both, the Python controller); the Gauss-Seidel run
with the slaves' Python methods (without their compiled ones, ``pneumo_fmu.fmi._slavec``);
libcosim on the same FMUs (where libcosimpy is installed); the FMI 3.0 variants of the three
FMUs (``fmi3/``, fmpy's FMU3Slave, the ctypes loop) in both couplings. Each variant's figure
is the median wall time of the whole call as a user makes it (``co_simulate``: load,
initialise, step, record), printed with the real-time factor, the ratio to the reference
engine of the same library code, the cost per step and the peak memory of one run
(tracemalloc). Then the ratios the speed work is judged by, the controller FMU's doStep
latency (median and p99), a sweep of short 1 s cases in one process against the reference
engine, the memory and mappings per case over a few thousand short runs in a fresh process,
and the scale test: a 600 s run streamed to CSV with every variable recorded at Ts, its
per-step cost against the 8 s run streamed the same way, and the peak RSS of the process that
ran them. After the interleaved rounds, on the same FMUs: the closed-loop PneumaticServo.fmu
run by fmpy's simulate_fmu, libcosim, and ecos in process and with each FMU in its own
proxyfmu process (where libcosimpy and ecospy are installed). The figures are printed and
written as JSON.

``--plant-only`` measures only the cost of the bench plant (docs/bench.md) against the
realistic one: a plant step alone (``Plant.step`` against ``BenchPlant.step`` on the same
recorded voltages) and the whole 8 s run in the reference engine and through the FMUs; it
writes ``benchmarks/bench_plant_results.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from pneumo_fmu.engines.master import CoupledSystem, co_simulate, native_loop_available
from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.fmi.build import build_all
from pneumo_fmu.model.config import SimulationConfig
from pneumo_fmu.model.params import ControllerGains

SCENARIO = SimulationConfig(law="twisting", scenario="tracking", plant="realistic")
BENCH_SCENARIO = SimulationConfig(law="twisting", scenario="tracking", plant="bench")


def _peak_of_one(fn):
    """Peak traced memory of one call [MiB]."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


class _Compiled:
    """Switch a compiled module on or off in every copy of the library loaded in this
    process (the host's and those bundled in the FMUs): the module attribute ``attr`` of
    every module whose name ends with ``suffix``; an object made afterwards follows."""

    def __init__(self, suffix, attr):
        self.suffix, self.attr = suffix, attr
        self.saved = {name: getattr(mod, attr) for name, mod in self._modules()}
        self.on = True

    def _modules(self):
        for name, mod in list(sys.modules.items()):
            if name.endswith(self.suffix) and hasattr(mod, self.attr):
                yield name, mod

    def set(self, on):
        """Switch; return whether that changed the state."""
        for name, mod in self._modules():
            setattr(mod, self.attr, self.saved.get(name) if on else None)
        changed, self.on = self.on != on, on
        return changed


def _interleaved(variants, runs):
    """Median wall time [s] of each variant, the variants run in turn ``runs`` times."""
    walls = {name: [] for name in variants}
    for _ in range(runs):
        for name, (fn, twin) in variants.items():
            twin()
            start = time.perf_counter()
            fn()
            walls[name].append(time.perf_counter() - start)
    return {name: statistics.median(w) for name, w in walls.items()}


def controller_latency(fmu_dir, n_steps=8000):
    """doStep latency of the controller FMU inside the coupled loop [us]: median, p99."""
    with CoupledSystem(SCENARIO, fmu_dir) as system:
        io_c, io_p, io_t = system.io_c, system.io_p, system.io_t
        lat = np.empty(n_steps)
        clock = time.perf_counter_ns
        for k in range(n_steps):
            t = k * SCENARIO.Ts
            io_c.set()
            t0 = clock()
            io_c.do_step(t, SCENARIO.Ts)
            lat[k] = clock() - t0
            io_c.get()
            io_p.set()
            io_p.do_step(t, SCENARIO.Ts)
            io_t.do_step(t, SCENARIO.Ts)
            io_p.get()
            io_t.get()
    lat /= 1e3
    return float(np.median(lat)), float(np.percentile(lat, 99))


def _streamed(fmu_dir, stop_time, tmp):
    config = SimulationConfig(stop_time=stop_time)
    start = time.perf_counter()
    co_simulate(config, fmu_dir, stream=Path(tmp) / f"run_{stop_time:g}.csv")
    wall = time.perf_counter() - start
    size = (Path(tmp) / f"run_{stop_time:g}.csv").stat().st_size / 2**20
    return wall, config.n_steps, size


def _long_run(fmu_dir, stop_time):
    """Child process of :func:`scale_test`: the 8 s and the long run, both streamed to CSV
    with every variable recorded at Ts; prints their figures and the peak RSS as JSON."""
    with tempfile.TemporaryDirectory() as tmp:
        _streamed(fmu_dir, 2 * SCENARIO.Ts, tmp)  # the first load of this process
        # the fixed cost of a run (initialise, reset, close; loaded once): a 2-step run
        setup = statistics.median(_streamed(fmu_dir, 2 * SCENARIO.Ts, tmp)[0] for _ in range(3))
        # 8 s runs before and after the long one (a drifting load on the machine hits both)
        short = [_streamed(fmu_dir, SCENARIO.duration, tmp) for _ in range(3)]
        wall, n, size = _streamed(fmu_dir, stop_time, tmp)
        short += [_streamed(fmu_dir, SCENARIO.duration, tmp) for _ in range(3)]
        wall_s, n_s = statistics.median(w for w, _, _ in short), short[0][1]
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"wall": wall, "n_steps": n, "size": size, "rss": rss, "setup": setup,
                      "per_step": (wall - setup) / n * 1e6,
                      "per_step_short": (wall_s - setup) / n_s * 1e6}))


def scale_test(fmu_dir, stop_time=600.0):
    """Long run against the 8 s run, both streamed, in a fresh process.

    Returns per-step cost of the long run and of the 8 s run [us], the peak RSS of the
    process [MiB], the long run's wall time [s] and file size [MiB].
    """
    res = _child("--child-long", stop_time, fmu_dir)
    return (res["per_step"], res["per_step_short"], res["rss"], res["wall"], res["size"],
            res["setup"])


def short_cases(fmu_dir, n_cases=200, stop_time=1.0):
    """Time per case [s] of ``n_cases`` short runs in this one process, FMU engine and
    reference engine, the cases interleaved (each a different position gain)."""
    cases = [SimulationConfig(stop_time=stop_time,
                              gains=ControllerGains(lambda_=15.0 + 10.0 * i / n_cases))
             for i in range(n_cases)]
    walls = {"fmu": 0.0, "reference": 0.0}
    for config in cases:
        start = time.perf_counter()
        co_simulate(config, fmu_dir)
        mid = time.perf_counter()
        simulate_reference(config)
        walls["fmu"] += mid - start
        walls["reference"] += time.perf_counter() - mid
    return {k: v / n_cases for k, v in walls.items()}


def _mappings():
    with open("/proc/self/maps") as maps:
        return sum(1 for _ in maps)


def _rss_mib():
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _soak(fmu_dir, n_runs):
    """Child process of :func:`soak_test`: ``n_runs`` short co_simulate calls; prints the
    growth of RSS and of /proc/self/maps per run as JSON."""
    config = SimulationConfig(stop_time=0.01)
    for _ in range(10):  # warm-up: the first loads, the allocator's pools
        co_simulate(config, fmu_dir)
    rss0, maps0 = _rss_mib(), _mappings()
    start = time.perf_counter()
    for _ in range(n_runs):
        co_simulate(config, fmu_dir)
    wall = time.perf_counter() - start
    rss1, maps1 = _rss_mib(), _mappings()
    print(json.dumps({"runs": n_runs, "rss_start": rss0, "rss_end": rss1,
                      "maps_start": maps0, "maps_end": maps1, "per_run_s": wall / n_runs,
                      "rss_per_run_MiB": (rss1 - rss0) / n_runs,
                      "maps_per_run": (maps1 - maps0) / n_runs}))


def _child(flag, value, fmu_dir):
    import subprocess

    out = subprocess.run([sys.executable, __file__, flag, str(value), "--fmu-dir", str(fmu_dir)],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def soak_test(fmu_dir, n_runs=3000):
    """Memory and mappings per run over ``n_runs`` short runs of 10 ms, in a fresh process."""
    return _child("--child-soak", n_runs, fmu_dir)


def plant_step_cost(fmu_dir, runs):
    """Cost of a bench-plant step against a realistic one.

    Returns ``{what: {"realistic": s, "bench": s, "ratio": bench / realistic}}`` for
    ``plant step`` (8000 plant steps on the voltages of the 8 s bench run, median of ``runs``,
    per step [us]), ``reference engine`` and ``fmu gauss-seidel`` (median wall time of the
    8 s run [s]).
    """
    data = simulate_reference(BENCH_SCENARIO).data
    voltages = list(zip(data["u_P"][:-1].tolist(), data["u_N"][:-1].tolist(), strict=True))
    Ts = BENCH_SCENARIO.Ts

    def steps(config):
        plant = config.make_plant()

        def run():
            plant.reset()
            step = plant.step
            for u_P, u_N in voltages:
                step(u_P, u_N, Ts)
        return run

    out = {}
    for what, make, scale in (
            ("plant step [us]", steps, 1e6 / len(voltages)),
            ("reference engine [s]", lambda c: lambda: simulate_reference(c), 1.0),
            ("fmu gauss-seidel [s]", lambda c: lambda: co_simulate(c, fmu_dir), 1.0)):
        row = {}
        for name, config in (("realistic", SCENARIO), ("bench", BENCH_SCENARIO)):
            fn = make(config)
            fn()  # warm-up
            row[name] = statistics.median(_timed_once(fn) for _ in range(runs)) * scale
        row["ratio"] = row["bench"] / row["realistic"]
        out[what] = row
    return out


def _print_plant_cost(rows, runs):
    print(f"bench plant against realistic plant: 8 s tracking, twisting, Ts = 1 ms, median of "
          f"{runs} runs ({platform.processor() or platform.machine()}, Python "
          f"{platform.python_version()})")
    print(f"{'':<24}{'realistic':>11}{'bench':>11}{'bench / realistic':>19}")
    for what, row in rows.items():
        print(f"{what:<24}{row['realistic']:>11.3f}{row['bench']:>11.3f}{row['ratio']:>19.2f}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="rounds of every variant (default 5)")
    parser.add_argument("--json", default="benchmarks/results.json", help="output JSON file")
    parser.add_argument("--long", type=float, default=600.0, help="stop time of the scale "
                        "test [s] (default 600)")
    parser.add_argument("--cases", type=int, default=200, help="short 1 s cases in one "
                        "process (default 200)")
    parser.add_argument("--soak", type=int, default=5000, help="short 10 ms runs of the "
                        "memory and mappings test, in one fresh process (default 5000)")
    parser.add_argument("--fmu-dir", default=None, help="FMUs to use (default: build fresh)")
    parser.add_argument("--plant-only", action="store_true", help="only the cost of the "
                        "bench plant against the realistic one")
    parser.add_argument("--child-long", type=float, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--child-soak", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child_long is not None:
        _long_run(Path(args.fmu_dir), args.child_long)
        return 0
    if args.child_soak is not None:
        _soak(Path(args.fmu_dir), args.child_soak)
        return 0
    if not native_loop_available():
        print("the compiled loop pneumo_fmu.engines._cosim is not built: only the ctypes "
              "loop is measured", file=sys.stderr)
    if args.plant_only:
        with tempfile.TemporaryDirectory() as tmp:
            fmu_dir = Path(args.fmu_dir) if args.fmu_dir else Path(tmp) / "fmus"
            build_all(fmu_dir, only_if_needed=True)
            rows = plant_step_cost(fmu_dir, args.runs)
        _print_plant_cost(rows, args.runs)
        path = Path(args.json).with_name("bench_plant_results.json")
        path.write_text(json.dumps({"runs": args.runs, "bench_vs_realistic": rows}, indent=2))
        print(f"figures written to {path}")
        return 0

    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(args.fmu_dir) if args.fmu_dir else Path(tmp) / "fmus"
        build_all(fmu_dir, only_if_needed=True, fmi="both")
        sim_time = SCENARIO.duration
        n_steps = SCENARIO.n_steps
        co_simulate(SCENARIO, fmu_dir)  # loads the FMUs, hence the bundled controller copy
        # the controller's compiled twin (in the host and the FMU) and the slaves' compiled
        # methods (pneumo_fmu.fmi._slavec, in each FMU), switched per variant
        twin = _Compiled(".model.control.controller", "_controlc")
        core = _Compiled(".fmi.slave", "_slavec")
        setup_cfg = SimulationConfig(stop_time=2 * SCENARIO.Ts)

        def compiled(controller=True, slaves=True):
            def apply():
                twin.set(controller)
                if core.set(slaves):  # a run resets its instances at its end: the Python
                    co_simulate(setup_cfg, fmu_dir)  # slaves of the next run are made there
            return apply

        on, off = compiled(), compiled(controller=False)
        fast = native_loop_available()
        variants = {"reference": (lambda: simulate_reference(SCENARIO), on)}
        for coupling in ("gauss-seidel", "jacobi"):
            short = coupling.split("-")[0]
            if fast:
                variants[f"fmu {short} fast"] = (
                    lambda c=coupling: co_simulate(SCENARIO, fmu_dir, c, native=True), on)
            variants[f"fmu {short} ctypes"] = (
                lambda c=coupling: co_simulate(SCENARIO, fmu_dir, c, native=False), on)
            variants[f"fmu {short} FMI 3.0 ctypes"] = (
                lambda c=coupling: co_simulate(SCENARIO, fmu_dir, c, fmi=3), on)
        variants["reference, Python controller"] = (lambda: simulate_reference(SCENARIO), off)
        variants["fmu gauss fast, Python controller"] = (
            lambda: co_simulate(SCENARIO, fmu_dir, native=fast or None), off)
        variants["fmu gauss fast, Python slaves"] = (
            lambda: co_simulate(SCENARIO, fmu_dir, native=fast or None), compiled(slaves=False))
        for fn, switch in variants.values():  # warm-up: imports, caches
            switch()
            fn()
        medians = _interleaved(variants, args.runs)
        on()
        # the fixed cost of a co_simulate call: loading (cached), initialising, closing
        fixed = statistics.median(
            _timed_once(lambda: co_simulate(setup_cfg, fmu_dir)) for _ in range(5))
        median_us, p99_us = controller_latency(fmu_dir)
        cases = short_cases(fmu_dir, args.cases)
        # libcosim after the others, not interleaved: its worker threads outlive its runs
        # and would load the variant run after it
        try:
            from pneumo_fmu.engines.libcosim import simulate_libcosim
            from pneumo_fmu.fmi.ssp import write_ssp

            ssp = write_ssp(fmu_dir, Path(tmp) / "PneumaticServo.ssp")
            variants["libcosim"] = (lambda: simulate_libcosim(SCENARIO, ssp), on)
            simulate_libcosim(SCENARIO, ssp)

            def settled():  # libcosim's worker threads wind down before an FMU run
                on()
                time.sleep(0.5)

            # libcosim and the FMU engine in the same rounds, so that the ratio of their
            # medians is not that of two phases of a machine whose speed drifts
            paired_variants = {"libcosim": variants["libcosim"]}
            for short in ("gauss", "jacobi"):
                name = f"fmu {short} fast" if fast else f"fmu {short} ctypes"
                paired_variants[name] = (variants[name][0], settled)
            paired = _interleaved(paired_variants, args.runs)
            medians["libcosim"] = paired.pop("libcosim")
        except ImportError as exc:
            print(f"libcosim not measured: {exc}", file=sys.stderr)
        # the closed-loop FMU and ecos after the others too (ecos runs worker threads)
        from fmpy import simulate_fmu

        servo = str(fmu_dir / "PneumaticServo.fmu")
        after = {"closed-loop FMU": (lambda: simulate_fmu(
            servo, stop_time=sim_time, step_size=SCENARIO.Ts, output_interval=SCENARIO.Ts,
            output=["y", "u_P"]), on)}
        try:
            from pneumo_fmu.engines.ecos import EcosUnavailable, simulate_ecos

            simulate_ecos(SimulationConfig(stop_time=0.01), fmu_dir)  # probe
            after["ecos"] = (lambda: simulate_ecos(SCENARIO, fmu_dir), on)
            after["ecos isolated"] = (
                lambda: simulate_ecos(SCENARIO, fmu_dir, isolated=True), on)
        except (ImportError, EcosUnavailable) as exc:
            print(f"ecos not measured: {exc}", file=sys.stderr)
        for name, variant in after.items():
            variants[name] = variant
            variant[0]()  # warm-up
            medians.update(_interleaved({name: variant}, args.runs))
        on()
        rows = {}
        for name, wall in medians.items():
            fn, switch = variants[name]
            switch()
            ref = medians["reference, Python controller" if "Python controller" in name
                          else "reference"]
            rows[name] = {"median_wall_s": wall, "real_time_factor": sim_time / wall,
                          "ratio_to_reference": wall / ref, "us_per_step": wall / n_steps * 1e6,
                          "peak_memory_MiB": _peak_of_one(fn)}
        on()
        plant_cost = plant_step_cost(fmu_dir, args.runs)
        soak = soak_test(fmu_dir, args.soak)
        per_step_long, per_step_8, peak_long, wall_long, size_long, setup = scale_test(
            fmu_dir, args.long)

    print(f"pneumo-fmu benchmark: {sim_time:g} s tracking scenario, realistic plant, "
          f"Ts = {SCENARIO.Ts * 1e3:g} ms, median of {args.runs} interleaved rounds "
          f"({platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"load average {os.getloadavg()[0]:.1f})")
    print(f"{'engine':<36}{'wall [s]':>9}{'RTF':>8}{'/ reference':>13}{'us/step':>9}"
          f"{'peak [MiB]':>12}")
    for name, row in rows.items():
        print(f"{name:<36}{row['median_wall_s']:>9.3f}{row['real_time_factor']:>8.1f}"
              f"{row['ratio_to_reference']:>13.2f}{row['us_per_step']:>9.1f}"
              f"{row['peak_memory_MiB']:>12.1f}")
    gs = rows.get("fmu gauss fast", rows["fmu gauss ctypes"])
    ref = rows["reference"]
    overhead = (gs["median_wall_s"] - ref["median_wall_s"]) / n_steps * 1e6
    ratios = {"fmu_gs_over_reference": gs["ratio_to_reference"],
              "overhead_us_per_step": overhead,
              "fixed_cost_s": fixed}
    print(f"fmu gauss-seidel / reference (whole co_simulate, same library code): "
          f"{gs['ratio_to_reference']:.2f}; overhead {overhead:.1f} us per step "
          f"(fmu {gs['us_per_step']:.1f} - reference {ref['us_per_step']:.1f}); fixed cost of "
          f"a co_simulate call {fixed * 1e3:.1f} ms")
    py_gs, py_ref = rows["fmu gauss fast, Python controller"], rows[
        "reference, Python controller"]
    py_overhead = (py_gs["median_wall_s"] - py_ref["median_wall_s"]) / n_steps * 1e6
    ratios["python_controller"] = {"fmu_gs_over_reference": py_gs["ratio_to_reference"],
                                   "overhead_us_per_step": py_overhead}
    print(f"  with the Python controller in both engines: {py_gs['ratio_to_reference']:.2f}; "
          f"overhead {py_overhead:.1f} us per step")
    py_slaves = rows["fmu gauss fast, Python slaves"]
    ratios["python_slaves"] = {"fmu_gs_over_reference": py_slaves["ratio_to_reference"],
                               "compiled_over_python": py_slaves["median_wall_s"]
                               / gs["median_wall_s"]}
    print(f"  with the slaves' Python methods (no pneumo_fmu.fmi._slavec): "
          f"{py_slaves['ratio_to_reference']:.2f}; the compiled methods are "
          f"{ratios['python_slaves']['compiled_over_python']:.2f} x faster")
    if fast:
        for short in ("gauss", "jacobi"):
            speed = (rows[f"fmu {short} ctypes"]["median_wall_s"]
                     / rows[f"fmu {short} fast"]["median_wall_s"])
            ratios[f"fast_over_ctypes_{short}"] = speed
            print(f"fast path vs ctypes fallback ({short}): {speed:.2f} x faster")
    if "libcosim" in rows:
        for short in ("gauss", "jacobi"):
            name = f"fmu {short} fast" if fast else f"fmu {short} ctypes"
            speed = rows["libcosim"]["median_wall_s"] / paired[name]
            ratios[f"fmu_{short}_vs_libcosim"] = speed
            print(f"{name} vs libcosim on the same FMUs: {speed:.1f} x faster (libcosim "
                  f"{rows['libcosim']['median_wall_s']:.3f} s, {name} {paired[name]:.3f} s, "
                  "in the same rounds)")
    for name in ("ecos", "ecos isolated"):
        if name in rows:
            gs_name = "fmu gauss fast" if fast else "fmu gauss ctypes"
            speed = rows[name]["median_wall_s"] / rows[gs_name]["median_wall_s"]
            ratios[f"fmu_gauss_vs_{name.replace(' ', '_')}"] = speed
            print(f"{gs_name} vs {name} on the same FMUs: {speed:.1f} x faster")
    fmi3 = {}
    for short in ("gauss", "jacobi"):
        name = f"fmu {short} fast" if fast else f"fmu {short} ctypes"
        fmi3[short] = (rows[f"fmu {short} FMI 3.0 ctypes"]["median_wall_s"]
                       / rows[name]["median_wall_s"])
        fmi3[f"{short}_vs_fmi2_ctypes"] = (rows[f"fmu {short} FMI 3.0 ctypes"]["median_wall_s"]
                                           / rows[f"fmu {short} ctypes"]["median_wall_s"])
    ratios["fmi3_over_fmi2"] = fmi3
    print(f"FMI 3.0 (ctypes loop) / FMI 2.0 ({'fast' if fast else 'ctypes'}): gauss "
          f"{fmi3['gauss']:.2f}, jacobi {fmi3['jacobi']:.2f}; / FMI 2.0 ctypes: gauss "
          f"{fmi3['gauss_vs_fmi2_ctypes']:.2f}, jacobi {fmi3['jacobi_vs_fmi2_ctypes']:.2f}")
    print(f"controller doStep latency: median {median_us:.1f} us, p99 {p99_us:.1f} us")
    print(f"{args.cases} short cases of 1 s in one process: fmu {cases['fmu'] * 1e3:.1f} ms "
          f"per case, reference {cases['reference'] * 1e3:.1f} ms per case "
          f"({cases['fmu'] / cases['reference']:.2f} x)")
    print(f"{soak['runs']} runs of 10 ms in a fresh process: {soak['per_run_s'] * 1e3:.2f} ms "
          f"per run, RSS {soak['rss_start']:.0f} -> {soak['rss_end']:.0f} MiB "
          f"({soak['rss_per_run_MiB'] * 1024:+.2f} KiB per run), mappings "
          f"{soak['maps_start']} -> {soak['maps_end']} ({soak['maps_per_run']:+.3f} per run)")
    print(f"{args.long:g} s run streamed to CSV ({size_long:.0f} MiB): {wall_long:.1f} s, "
          f"{per_step_long:.1f} us/step vs {per_step_8:.1f} us/step for the 8 s run streamed "
          f"({100 * (per_step_long / per_step_8 - 1):+.1f} %; per step after the fixed "
          f"{setup:.3f} s of loading and initialising), peak RSS of that process "
          f"{peak_long:.0f} MiB")
    _print_plant_cost(plant_cost, args.runs)
    max_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"process peak RSS: {max_rss:.0f} MiB")
    out = {
        "scenario": "tracking, realistic, 8 s, Ts = 1 ms", "runs": args.runs,
        "load_average": os.getloadavg()[0], "engines": rows, "ratios": ratios,
        "controller_doStep_us": {"median": median_us, "p99": p99_us},
        "short_cases": {"cases": args.cases, "stop_time_s": 1.0,
                        "fmu_s_per_case": cases["fmu"],
                        "reference_s_per_case": cases["reference"]},
        "soak": soak,
        "long_run": {"stop_time_s": args.long, "wall_s": wall_long,
                     "per_step_us": per_step_long, "per_step_us_8s": per_step_8,
                     "fixed_cost_s": setup,
                     "peak_rss_MiB": peak_long},
        "process_peak_rss_MiB": max_rss,
        "bench_vs_realistic": plant_cost,
    }
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=2))
    print(f"figures written to {args.json}")
    return 0


def _timed_once(fn):
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


if __name__ == "__main__":
    sys.exit(main())
