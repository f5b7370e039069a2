"""powder beside SPlisHSPlasH (PyPI pysplishsplash: its WCSPH and DFSPH) on the same dam break,
at the same particle count, on the same machine, in one run.

The scene is examples/dam_break.toml (Martin & Moyce 1952, a = 2.25 in, column a x 2a in a
5a x 2.5a tank) as a slab N layers deep. powder runs it with periodic slab faces;
SPlisHSPlasH has no periodic boundaries, so its slab has walls (boundary particles, Akinci
et al. 2012) at both faces. Both are scored by the largest relative error of the front against
Martin & Moyce (simulated time shifted by the gate's +0.175, as in tests/dam_break.rs).
Timing: SPlisHSPlasH's steps only (its scene set-up and this script's front sampling
excluded); powder's is `simulate`'s own wall time for the run, which also holds its
readback and log writing (about 1 % of it, see `powder bench`).

Settings: each code with its own recommended settings; nothing is matched, so the table is
the time each code takes to the same answer, and the front error says whether it is the
same answer. powder runs the numerics of its bundled dam break (Wendland C2, h = 1.3 dx,
CFL 0.25 on its sound speed c0 = 10 sqrt(2 g H), the Riemann dissipation, free-slip walls),
SPlisHSPlasH as its own dam-break scenes set it up (own_settings: WCSPH with its default
stiffness 50 000 on the acoustic step, DFSPH with its default tolerances on its adaptive
CFL step; Akinci boundary particles; its standard viscosity 0.01). Each front is the
largest x of any fluid particle, and the x that 99 % stay behind; a code whose 99 % front
is more than SANE (20 %) off Martin & Moyce is reported as a broken set-up and the script
exits 1. (Before 2026-12-21 the slab gave SPlisHSPlasH's WCSPH powder's sound speed and
step, which hid how many fewer steps its softer fluid takes.)

With --closed-box it runs the closed 3-D box of issue 20 instead (a = 0.5 m column
a x 2a x a against the back wall of a closed 4a x 2.4a x a tank, spacing 0.02 m, to
T = 2.5); with several --n the slab at each resolution, in one run.

In both modes the row "powder cpu dfsph" is the same scene with powder's divergence-free
solve at its defaults (numerics.formulation = "dfsph" in place of the dissipation: CFL 0.4
on the flow speed, density error 0.01 %, divergence error 0.1 % per step), on the CPU
reference (with --gpu also on the GPU path).

    LD_PRELOAD=/lib/x86_64-linux-gnu/libGLdispatch.so.0 python3 scripts/peers_splishsplash.py [--n 14 [20 ...]] [--layers 8] [--T 2] [--closed-box]

(the preload works around the wheel's bundled libGLdispatch clashing with Mesa's libGLX,
which crashes the import; scripts/peers_splishsplash.sh sets it.) Prints a markdown table.
"""

import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
POWDER = REPO / "target" / "release" / "powder"
A = 0.05715
G = 9.81
SHIFT = 0.175
# SPlisHSPlasH's own dam-break scenes start the fluid block one particle diameter from the
# walls; its lattice then sits GAP = 3 radii further from them than powder's (which starts
# half a spacing from a wall). With less, the particles in the floor's corners start
# overdense (Akinci boundary particles) and squirt ahead as a thin jet. The front is
# measured from the column's own back face, so the shift does not enter the error.
GAP = float(os.environ.get("PEERS_GAP", "3"))


def experiment():
    rows = []
    for line in (REPO / "tests" / "data" / "martin_moyce_1952_front.csv").read_text().splitlines():
        if line.startswith("#") or line.startswith("T"):
            continue
        t, z = line.split(",")[:2]
        rows.append((float(t), float(z)))
    return rows


SAMPLES = 60
# The second front: the x that all but this share of the fluid particles stay behind. A
# thin jet of a few particles racing ahead along the floor leads the largest-x front but not
# the front Martin & Moyce filmed.
JET_SHARE = 0.01


def fronts(xs, half):
    """(largest x, the (1 - JET_SHARE) quantile of x) of particle centres, plus half a
    spacing: the edge of the particle, as powder's front_position diagnostic counts it (the
    column starts with its front at x = a)."""
    xs = sorted(xs)
    return xs[-1] + half, xs[min(len(xs) - 1, int((1 - JET_SHARE) * len(xs)))] + half


def front_error(samples, a=A):
    """samples: (t [s], front x [m]) -> max relative error vs Martin & Moyce, for a column
    of width a (Froude scaling: Z = x/a against T = t sqrt(2 g / a) at any size)."""
    scale = math.sqrt(2 * G / a)
    pts = sorted((t * scale, x / a) for t, x in samples)
    worst = 0.0
    for t_exp, z_exp in experiment():
        t = t_exp - SHIFT
        if t_exp <= SHIFT or t_exp > 3.0 or t > pts[-1][0] + 1e-9:
            continue
        k = max(1, min(len(pts) - 1, next((i for i, p in enumerate(pts) if p[0] >= t), len(pts) - 1)))
        (t0, z0), (t1, z1) = pts[k - 1], pts[k]
        z = z0 + (z1 - z0) * (t - t0) / (t1 - t0)
        worst = max(worst, abs(z - z_exp) / z_exp)
    return worst


def slab_text(n, layers):
    """examples/dam_break.toml as a slab `layers` spacings deep at a/n."""
    dx = A / n
    text = (REPO / "examples" / "dam_break.toml").read_text()
    text = text.replace("spacing = 0.0028575", f"spacing = {dx!r}")
    depth = layers * dx
    text = text.replace("max = [0.28575, 0.142875, 0.02]", f"max = [0.28575, 0.142875, {depth!r}]")
    text = text.replace("max = [0.05715, 0.1143, 0.02]", f"max = [0.05715, 0.1143, {depth!r}]")
    return text


# The closed 3-D box of issue 20: a column a x 2a x a against the back wall of a closed
# 4a x 2.4a x a tank, a = 0.5 m, spacing 0.02 m (25 particles across a), to t = 0.4 s
# (T = 2.5).
BOX_A = 0.5
BOX_DX = 0.02


def closed_box_text(dx):
    """The closed box with powder's recommended numerics: those of examples/dam_break.toml
    (Wendland C2, h = 1.3 dx, CFL 0.25, c0 = 10 sqrt(2 g H), the Riemann dissipation),
    free-slip walls."""
    a = BOX_A
    return f"""name = "closed_box"
[domain]
min = [0.0, 0.0, 0.0]
max = [{4 * a!r}, {2.4 * a!r}, {a!r}]
[gravity]
vector = [0.0, -9.81, 0.0]
[material]
density = 1000.0
viscosity = 1.0e-6
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [{a!r}, {2 * a!r}, {a!r}]
[walls]
slip = "free-slip"
[resolution]
spacing = {dx!r}
[numerics]
dissipation = "riemann"
[output]
end_time = 1.0
frame_every = 1.0
diagnostics_every = 0.01
"""


def dfsph_text(text):
    """The same scene with powder's divergence-free solve at its defaults (CPU reference
    only so far): the dissipation, which scales with a sound speed, goes."""
    text = re.sub(r'(?m)^dissipation = "riemann"$', 'formulation = "dfsph"', text)
    assert 'formulation = "dfsph"' in text, "the scene has no dissipation line to replace"
    return text


def powder_run(backend, text, dx, until, work, a=A, label=None):
    scene = work / "dam.toml"
    scene.write_text(text)
    log = work / f"powder-{backend}.mcap"
    env = dict(os.environ, WGPU_BACKEND=os.environ.get("WGPU_BACKEND", "vulkan"))
    every = until / SAMPLES
    proc = subprocess.run([str(POWDER), "simulate", str(scene), "-o", str(log), "--force", "--until", repr(until),
                           "--backend", backend, "--frame-every", repr(every)],
                          capture_output=True, text=True, env=env, check=True)
    m = re.search(r"(\d+) fluid \+ \d+ wall particles, (\d+) steps to t = [0-9.]+ s in ([0-9.]+) s", proc.stderr)
    fluid, steps, wall = int(m.group(1)), int(m.group(2)), float(m.group(3))
    # The fronts of each frame, from powder's own frame export.
    largest, bulk = [], []
    for k in range(SAMPLES + 1):
        out = work / "frame.csv"
        subprocess.run([str(POWDER), "inspect", str(log), "--frame", repr(k * every), "--out", str(out), "--force"],
                       capture_output=True, check=True)
        lines = out.read_text().splitlines()
        col = lines[0].split(",").index("x")
        hi, q = fronts([float(l.split(",")[col]) for l in lines[1:]], 0.5 * dx)
        largest.append((k * every, hi))
        bulk.append((k * every, q))
    return {"code": label or f"powder {backend}", "fluid": fluid, "steps": steps, "wall": wall,
            "error": front_error(largest, a), "error_bulk": front_error(bulk, a)}


# A peer's front further than this from Martin & Moyce (worst over their points, the 99 %
# front) is a broken set-up, not a slower code: the experiment's scatter is about 5 % and
# the gap every code here shows at these resolutions 7-10 %.
SANE = 0.20


def own_settings(config, method, r):
    """SPlisHSPlasH's own recommended settings, as its bundled dam-break scenes use them:
    DFSPH with its default tolerances (density 0.01 %, divergence 0.1 %) on its adaptive
    CFL step (factor 0.4, at most 5 ms); WCSPH with its default stiffness 50 000 and
    exponent 7 on the acoustic step at the same factor (its adaptive step follows the flow's
    speed only, which a weakly compressible solver cannot): 0.4 (2 r) / c,
    c = sqrt(stiffness exponent / rho0) = 18.7 m/s."""
    config.update({"cflMethod": 1, "cflFactor": 0.4, "cflMaxTimeStepSize": 0.005, "timeStepSize": 0.0001})
    if method == 0:
        stiffness, exponent = 50000.0, 7
        c = math.sqrt(stiffness * exponent / 1000.0)
        config.update({"cflMethod": 0, "timeStepSize": 0.4 * 2 * r / c})
        config["WCSPH"] = {"stiffness": stiffness, "exponent": exponent}
    return config


def splishsplash_scene(method, n, layers, until):
    dx = A / n
    r = dx / 2
    depth = layers * dx
    config = {
        "particleRadius": r,
        "numberOfStepsPerRenderUpdate": 1,
        "simulationMethod": method,
        "gravitation": [0, -G, 0],
        "stopAt": until,
        # Akinci et al. 2012 boundary particles, as its WCSPH scenes use. (Its default, the
        # volume maps of Bender et al. 2019, gave the fluid in the corners of this thin slab
        # three times the rest density at the start.)
        "boundaryHandlingMethod": 0,
        "enableVTKExport": False,
        "enablePartioExport": False,
    }
    own_settings(config, method, r)
    # The tank 5a x 2.5a x depth; UnitBox is centred on the origin, mapInvert keeps the fluid inside.
    # The slab is 2 GAP r deeper than powder's, so the lattice keeps GAP r from its faces too.
    L, H, D = 5 * A, 2.5 * A, depth + 2 * GAP * r
    return {
        "Configuration": config,
        "Materials": [{"id": "Fluid", "density0": 1000, "viscosityMethod": 1,
                       "Standard viscosity": {"viscosity": 0.01}}],
        "RigidBodies": [{
            "geometryFile": str(Path(sys.executable).parent / "data" / "models" / "UnitBox.obj"),
            "translation": [L / 2, H / 2, D / 2], "rotationAxis": [1, 0, 0], "rotationAngle": 0,
            "scale": [L, H, D], "color": [0.1, 0.4, 0.6, 1.0], "isDynamic": False, "isWall": True,
            "mapInvert": True, "mapThickness": 0.0,
            # One volume-map cell per particle spacing (finer costs minutes to build).
            "mapResolution": [round(L / dx), round(H / dx), 2 * layers],
        }],
        # SPlisHSPlasH fills a block with a lattice one diameter in from its faces: this
        # block gives the same n x 2n x layers lattice as powder's.
        "FluidBlocks": [{"denseMode": 0, "start": [-r, -r, -r], "end": [A + r, 2 * A + r, depth + r],
                         "translation": [GAP * r, GAP * r, GAP * r], "scale": [1, 1, 1]}],
    }


def splishsplash_box_scene(method, until):
    """The closed box with SPlisHSPlasH's own recommended settings ([`own_settings`]),
    Akinci et al. 2012 boundary particles, its standard viscosity 0.01, the fluid block GAP
    radii off the walls."""
    r = BOX_DX / 2
    a = BOX_A
    config = own_settings({
        "particleRadius": r,
        "numberOfStepsPerRenderUpdate": 1,
        "simulationMethod": method,
        "gravitation": [0, -G, 0],
        "stopAt": until,
        "boundaryHandlingMethod": 0,
        "enableVTKExport": False,
        "enablePartioExport": False,
    }, method, r)
    L, H, D = 4 * a, 2.4 * a, a
    return {
        "Configuration": config,
        "Materials": [{"id": "Fluid", "density0": 1000, "viscosityMethod": 1,
                       "Standard viscosity": {"viscosity": 0.01}}],
        "RigidBodies": [{
            "geometryFile": str(Path(sys.executable).parent / "data" / "models" / "UnitBox.obj"),
            "translation": [L / 2, H / 2, D / 2], "rotationAxis": [1, 0, 0], "rotationAngle": 0,
            "scale": [L, H, D], "color": [0.1, 0.4, 0.6, 1.0], "isDynamic": False, "isWall": True,
            "mapInvert": True, "mapThickness": 0.0,
            "mapResolution": [round(L / BOX_DX), round(H / BOX_DX), round(D / BOX_DX)],
        }],
        # The column a x 2a x a, less GAP radii on the three walled sides it touches.
        "FluidBlocks": [{"denseMode": 0, "start": [-r, -r, -r], "end": [a + r - GAP * r, 2 * a + r - GAP * r, a + r - 2 * GAP * r],
                         "translation": [GAP * r, GAP * r, GAP * r], "scale": [1, 1, 1]}],
    }


def splishsplash_run(method, n, layers, until, work, box=False):
    import pysplishsplash as sph  # noqa: E402 (needs the LD_PRELOAD above)

    name = {0: "WCSPH", 4: "DFSPH"}[method]
    r = BOX_DX / 2 if box else A / n / 2
    a = BOX_A if box else A
    scene = work / f"sph-{name}.json"
    config = splishsplash_box_scene(method, until) if box else splishsplash_scene(method, n, layers, until)
    scene.write_text(json.dumps(config, indent=1))
    base = sph.Exec.SimulatorBase()
    base.init(sceneFile=str(scene), programName="powder peers", useCache=False, outputDir=str(work / name),
              initialPause=False, useGui=False, stopAt=until)
    # Called after every step: count it, sample the front now and then, and keep the time
    # spent here out of the solver's.
    state = {"steps": 0, "samples": [], "bulk": [], "next": 0.0, "in_cb": 0.0, "first": None, "last": None}
    every = until / SAMPLES

    def after_step():
        t0 = time.perf_counter()
        state["steps"] += 1
        # The solver's time runs from the end of the first step to the end of the last: the
        # set-up (volume map) that runSimulation does before its first step stays out.
        if state["first"] is None:
            state["first"] = t0
            state["in_cb"] = 0.0
        state["last"] = t0
        tm = sph.TimeManager.getCurrent()
        if tm.getTime() >= state["next"]:
            fluid = sph.Simulation.getCurrent().getFluidModel(0)
            hi, q = fronts([fluid.getPosition(i)[0] - GAP * r for i in range(fluid.numActiveParticles())], r)
            state["samples"].append((tm.getTime(), hi))
            state["bulk"].append((tm.getTime(), q))
            state["next"] += every
        state["in_cb"] += time.perf_counter() - t0

    base.setTimeStepCB(after_step)
    base.initSimulation()
    count = sph.Simulation.getCurrent().getFluidModel(0).numActiveParticles()
    fluid0 = sph.Simulation.getCurrent().getFluidModel(0)
    start = fronts([fluid0.getPosition(i)[0] - GAP * r for i in range(count)], r)
    base.runSimulation()
    if box:
        # The closed box's column is GAP radii narrower than a where it meets the walls
        # (SPlisHSPlasH's block keeps off every wall): measure its travel from its own
        # start, so the front reads a + travel as powder's does.
        state["samples"] = [(t, a + x - start[0]) for t, x in state["samples"]]
        state["bulk"] = [(t, a + x - start[1]) for t, x in state["bulk"]]
    # Steps after the first one, and the time they took less the callback's own.
    steps = state["steps"] - 1
    solver_s = state["last"] - state["first"] - state["in_cb"]
    base.cleanup()
    return {"code": f"SPlisHSPlasH {name}", "fluid": count, "steps": steps, "wall": solver_s,
            "error": front_error(state["samples"], a), "error_bulk": front_error(state["bulk"], a)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, nargs="+", default=[14], help="particles across the column width a (several: a series)")
    ap.add_argument("--layers", type=int, default=8, help="slab depth in particle spacings")
    ap.add_argument("--T", type=float, default=None, help="end time T = t sqrt(2g/a) (default 2, closed box 2.5)")
    ap.add_argument("--gpu", action="store_true", help="also run powder's GPU path")
    ap.add_argument("--closed-box", action="store_true",
                    help="the closed 3-D box (a = 0.5 m, spacing 0.02 m, to T = --T, default 2.5)")
    ap.add_argument("--alternate", type=int, default=0, metavar="N",
                    help="with --closed-box: only powder's dfsph and SPlisHSPlasH DFSPH, one after the other, N rounds, "
                         "each round's ratio (a shared machine's speed drifts over minutes; alternating keeps it out)")
    args = ap.parse_args()
    box = args.closed_box
    if args.alternate:
        if not box:
            sys.exit("peers_splishsplash: --alternate needs --closed-box")
        return alternate(args.alternate, args.T if args.T is not None else 2.5)
    a = BOX_A if box else A
    big_t = args.T if args.T is not None else (2.5 if box else 2.0)
    until = big_t / math.sqrt(2 * G / a)
    broken = []
    for n in ([None] if box else args.n):
        with tempfile.TemporaryDirectory() as d:
            work = Path(d)
            if box:
                text, dx = closed_box_text(BOX_DX), BOX_DX
            else:
                text, dx = slab_text(n, args.layers), A / n
            rows = [powder_run("cpu", text, dx, until, work, a)]
            if args.gpu:
                rows.append(powder_run("gpu", text, dx, until, work, a))
            rows.append(powder_run("cpu", dfsph_text(text), dx, until, work, a, "powder cpu dfsph"))
            if args.gpu:
                rows.append(powder_run("gpu", dfsph_text(text), dx, until, work, a, "powder gpu dfsph"))
            rows.append(splishsplash_run(0, n, args.layers, until, work, box))
            rows.append(splishsplash_run(4, n, args.layers, until, work, box))
        if box:
            print(f"closed-box dam break, a = {a} m, spacing {BOX_DX} m, each code's own settings, "
                  f"T = {big_t} (t = {until:.4f} s); machine: {os.cpu_count()} logical CPUs")
        else:
            print(f"dam break, a/{n}, slab {args.layers} layers, each code's own settings, T = {big_t} "
                  f"(t = {until:.4f} s); machine: {os.cpu_count()} logical CPUs")
        print()
        table(rows, until)
        print()
        broken += [f"{r['code']}{'' if box else f' at a/{n}'} ({100 * r['error_bulk']:.0f} %)" for r in rows if not r["error_bulk"] <= SANE]
    if broken:
        print(f"NOT SANE (front more than {100 * SANE:g} % off Martin & Moyce, a broken set-up): " + ", ".join(broken))
        sys.exit(1)
    print(f"every front within {100 * SANE:g} % of Martin & Moyce")


def alternate(rounds, big_t):
    """powder's dfsph and SPlisHSPlasH DFSPH on the closed box, alternated `rounds` times:
    each round's wall times and their ratio, then the range."""
    until = big_t / math.sqrt(2 * G / BOX_A)
    text = dfsph_text(closed_box_text(BOX_DX))
    print(f"closed-box dam break, a = {BOX_A} m, spacing {BOX_DX} m, T = {big_t}: powder dfsph and SPlisHSPlasH DFSPH "
          f"alternated, {rounds} rounds; machine: {os.cpu_count()} logical CPUs")
    print()
    ratios, lines = [], []
    for k in range(rounds):
        with tempfile.TemporaryDirectory() as d:
            ours = powder_run("cpu", text, BOX_DX, until, Path(d), BOX_A, "powder cpu dfsph")
            peer = splishsplash_run(4, None, 8, until, Path(d), True)
        ratios.append(ours["wall"] / peer["wall"])
        lines.append(f"| {k + 1} | {ours['wall']:.2f} | {ours['steps']} | {100 * ours['error']:.1f} % | {peer['wall']:.2f} | "
                     f"{peer['steps']} | {100 * peer['error']:.1f} % | {ratios[-1]:.2f}x |")
    # The table after the last round: SPlisHSPlasH prints its own timings after each run.
    print("| round | powder dfsph wall s | steps | front error | SPlisHSPlasH DFSPH wall s | steps | front error | ratio |")
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(lines))
    print()
    print(f"powder dfsph takes {min(ratios):.2f}-{max(ratios):.2f}x SPlisHSPlasH DFSPH's wall time")


def table(rows, until):
    cpu = rows[0]
    print(f"| code | fluid particles | steps | solver wall s | wall s per simulated s | particle-steps/s | vs powder cpu | "
          f"front error (largest x) | front error ({100 * (1 - JET_SHARE):g} % of particles behind) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        rate = r["fluid"] * r["steps"] / r["wall"]
        base_rate = cpu["fluid"] * cpu["steps"] / cpu["wall"]
        print(f"| {r['code']} | {r['fluid']} | {r['steps']} | {r['wall']:.2f} | {r['wall'] / until:.1f} | {rate:.3e} | "
              f"{rate / base_rate:.2f}x | {100 * r['error']:.1f} % | {100 * r['error_bulk']:.1f} % |")


if __name__ == "__main__":
    main()
