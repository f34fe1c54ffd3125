#!/usr/bin/env python3
"""Regenerates stage-fe/tests/fixtures/solid-reference/reference.json: CalculiX solid models of the
stage at fixed designs, each at a reference mesh and a 30% coarser mesh (convergence check).

    python3 scripts/solid-reference/run_reference.py            # all designs (resumes a partial file)
    python3 scripts/solid-reference/run_reference.py --only case2_baseline_opt,paper_case1
    python3 scripts/solid-reference/run_reference.py --fresh     # ignore what the JSON already holds

Writes the JSON after every design, so an interrupted run keeps what is done.
"""
import argparse
import datetime
import hashlib
import json
import os
import random
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import stage_solid as ss  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
OUT = os.path.join(ROOT, "stage-fe", "tests", "fixtures", "solid-reference", "reference.json")

SEED = 13            # Latin hypercube seed (Python's random.Random, Mersenne Twister)
N_LHS = 8
BOUNDS = [(1, 12), (1, 10), (20, 130), (1, 10), (1, 60)]   # t_b, w_e, s, w_i, h_r (mm), both cases
N_FLEX = 10          # flexible modes recorded
N_SPARE = 2          # extra eigenpairs asked of ARPACK beyond 6 rigid + N_FLEX
H_REF = 7.7          # reference mesh target element size (mm), in-plane and vertical
REFINE = 1.3         # the check mesh is REFINE x coarser in every direction (h = 10 mm)
TOL = 0.003          # target max |relative change| on the first 6 flexible modes
H_MIN = 3.0          # never refine below this (run time)
H_MIN_MM = [H_MIN]   # the limit in force (--h-min)

NAMED = [
    ("case2_baseline_opt", [3.216, 2.722, 91.264, 2.722, 29.857], True),
    ("case2_proposed_opt", [1.0, 1.0, 64.792, 1.0, 19.488], True),
    ("case1_baseline_opt", [6.853, 1.028, 20.097, 9.486, 1.0], False),
    ("paper_case1", [1.0, 1.0, 65.87, 1.0, 12.74], False),
]
CORNERS = [
    ("deep_ribs", [3.0, 3.0, 75.0, 3.0, 30.0], False),
    ("deep_ribs_mag", [3.0, 3.0, 75.0, 3.0, 30.0], True),
    ("thick_plate_wide_deep", [10.0, 8.0, 75.0, 8.0, 40.0], False),
    ("thick_plate_mag", [12.0, 4.0, 100.0, 4.0, 20.0], True),
    ("wide_shallow", [4.0, 8.0, 50.0, 8.0, 4.0], False),
    ("wide_shallow_mag", [2.0, 6.0, 100.0, 6.0, 3.0], True),
    ("max_corner_mag", [12.0, 10.0, 130.0, 10.0, 60.0], True),
    ("min_corner", [1.0, 1.0, 20.0, 1.0, 1.0], False),
]


def lhs_designs(n=N_LHS, seed=SEED):
    """Latin hypercube over BOUNDS (one point per 1/n stratum in every coordinate, random position
    in the stratum), rounded to 0.001 mm; magnets on for half of them, by a random permutation."""
    rng = random.Random(seed)
    cols = []
    for lo, hi in BOUNDS:
        perm = list(range(n))
        rng.shuffle(perm)
        cols.append([round(lo + (hi - lo) * (p + rng.random()) / n, 3) for p in perm])
    mags = [True] * (n // 2) + [False] * (n - n // 2)
    rng.shuffle(mags)
    return [("lhs%d" % (k + 1), [cols[d][k] for d in range(5)], mags[k]) for k in range(n)]


def all_designs():
    return NAMED + CORNERS + lhs_designs()


def perimeter(lx, ly, width, height):
    """The four edge ribs of an lx x ly plate (edge to edge, corners overlapping once)."""
    return ([dict(axis="x", centre=s * (ly / 2 - width / 2), width=width, height=height) for s in (-1, 1)]
            + [dict(axis="y", centre=s * (lx / 2 - width / 2), width=width, height=height) for s in (-1, 1)])


def rib(axis, centre, width, height, extent=None):
    r = dict(axis=axis, centre=centre, width=width, height=height)
    if extent is not None:
        r["extent"] = extent
    return r


def general_designs():
    """Issue 28's general stages (dimensions where the optimizer goes: 1-3 mm plates, 1-4 mm ribs,
    5-30 mm tall): a rectangular plate with uneven inner ribs; uneven ribs of different heights,
    two of them shorter than edge to edge; NdFeB blocks along the long edges, away from the corners;
    steel blocks inside the plate, no symmetry."""
    L = ss.Layout
    return [
        L("rect_400x250", 400, 250, 2.0,
          perimeter(400, 250, 2.0, 15.0)
          + [rib("x", -55.0, 1.5, 12.0), rib("x", 40.0, 2.5, 12.0),
             rib("y", -120.0, 2.0, 12.0), rib("y", -20.0, 1.5, 12.0), rib("y", 95.0, 3.0, 12.0)]),
        L("uneven_rib_heights", 320, 280, 1.5,
          perimeter(320, 280, 2.5, 20.0)
          + [rib("x", -85.0, 1.0, 8.0), rib("x", -10.0, 3.0, 26.0), rib("x", 75.0, 2.0, 14.0),
             rib("y", -95.0, 4.0, 18.0),
             rib("y", 30.0, 1.5, 10.0, extent=(-10.0, 140.0)),     # from the deep rib to the edge
             rib("y", 105.0, 2.0, 6.0, extent=(-85.0, 75.0))]),    # between two ribs
        L("blocks_long_edges", 450, 300, 2.0,
          perimeter(450, 300, 2.0, 15.0)
          + [rib("x", 0.0, 2.0, 15.0)] + [rib("y", c, 2.0, 15.0) for c in (-110.0, 0.0, 110.0)],
          blocks=[dict(centre=(cx, cy), size=(50.0, 40.0, 8.0), material=ss.NDFEB)
                  for cy in (-130.0, 130.0) for cx in (-150.0, 0.0, 150.0)]),
        L("steel_blocks_inside", 360, 240, 2.5,
          perimeter(360, 240, 2.0, 10.0)
          + [rib("x", 20.0, 2.0, 10.0), rib("y", -60.0, 2.0, 10.0), rib("y", 70.0, 2.0, 10.0)],
          blocks=[dict(centre=c, size=(30.0, 30.0, 10.0), material=ss.STEEL)
                  for c in ((-120.0, -60.0), (10.0, 70.0), (130.0, -40.0))]),
    ]


CACHE = os.path.join(ROOT, "out", "solid-reference-cache.json")   # per-mesh results (gitignored)


def _cache_load():
    try:
        with open(CACHE) as f:
            return json.load(f)
    except (OSError, ValueError):
        return {}


def _cache_store(key, value):
    c = _cache_load()
    c[key] = value
    os.makedirs(os.path.dirname(CACHE), exist_ok=True)
    with open(CACHE + ".tmp", "w") as f:
        json.dump(c, f)
    os.replace(CACHE + ".tmp", CACHE)


def stage_key(stage):
    """Cache key part of a five-parameter stage (as before the box solids, so old caches still hit)."""
    return [stage.t_b, stage.w_e, stage.s, stage.w_i, stage.h_r, stage.magnets]


def boxes_key(solid):
    text = json.dumps(solid.to_json(), sort_keys=True)
    return ["boxes", hashlib.sha256(text.encode()).hexdigest()[:16]]


def run_mesh(solid, key, h, use_cache=True):
    """One ccx run of `solid` (BoxSolid) at mesh size h; `key` names the design in the cache."""
    graded = bool(solid.graded_lines(0) or solid.graded_lines(1))
    key = json.dumps(key + [round(h, 6), ss.GRADE if graded else 0, ss.ELEMENT, 6 + N_FLEX + N_SPARE])
    if use_cache:
        hit = _cache_load().get(key)
        if hit is not None:
            return dict(hit, cached=True)
    m = solid.mesh(h)
    hz, secs, mass_ccx = ss.run_ccx(m, 6 + N_FLEX + N_SPARE)
    rigid, flex = ss.split_rigid(hz)
    if len(flex) < N_FLEX:
        raise RuntimeError("only %d flexible modes" % len(flex))
    r = {
        "h_mm": round(h, 4),
        "elements": m.n_elem,
        "nodes": m.n_node,
        "dof": 3 * m.n_node,
        "elements_per_material": {k: len(v) for k, v in m.elements.items()},
        "flexible_hz": [round(f, 5) for f in flex[:N_FLEX]],
        "rigid_hz_max": float("%.3g" % max(abs(f) for f in rigid)),
        "mass_mesh_kg": round(m.mass_kg(), 9),
        "mass_ccx_kg": None if mass_ccx is None else [round(v, 9) for v in mass_ccx],
        "run_seconds": round(secs, 1),
    }
    _cache_store(key, r)
    return r


def rel_change(coarse, ref):
    return [round(y / x - 1, 6) for x, y in zip(coarse, ref)]


MESH_KEYS = ("h_mm", "elements", "nodes", "dof", "elements_per_material", "run_seconds")


def converge(name, solid, key, cf, h_ref, log, use_cache=True):
    """Reference mesh h_ref and a check mesh REFINE x coarser; while the first 6 flexible modes move
    by more than TOL between them, the reference is refined by REFINE again (the old reference
    becomes the check mesh).  Checks mesh and ccx masses against the closed form `cf`."""
    h = h_ref
    coarse = run_mesh(solid, key, h * REFINE, use_cache)
    log("  %-22s h=%.3g: %d el, %d dof, %.0fs%s" % (name, h * REFINE, coarse["elements"], coarse["dof"],
                                                   coarse["run_seconds"], " (cached)" if coarse.get("cached") else ""))
    history = []
    while True:
        ref = run_mesh(solid, key, h, use_cache)
        rc = rel_change(coarse["flexible_hz"], ref["flexible_hz"])
        worst6 = max(abs(v) for v in rc[:6])
        log("  %-22s h=%.3g: %d el, %d dof, %.0fs%s, f1..6 %s, max|change| first 6 = %.3f%%" % (
            name, h, ref["elements"], ref["dof"], ref["run_seconds"], " (cached)" if ref.get("cached") else "",
            ref["flexible_hz"][:6], 100 * worst6))
        if worst6 <= TOL or h / REFINE < H_MIN_MM[0]:
            break
        history.append({"h_mm": coarse["h_mm"], "flexible_hz": coarse["flexible_hz"]})
        coarse, h = ref, h / REFINE
    for r in (ref, coarse):
        assert abs(r["mass_mesh_kg"] - cf) <= 1e-9 * cf, (name, r["mass_mesh_kg"], cf)
        assert r["mass_ccx_kg"] is None or all(abs(v / cf - 1) < 1e-5 for v in r["mass_ccx_kg"]), (name, r["mass_ccx_kg"], cf)
    return {
        "mass_kg": {"closed_form": round(cf, 9), "mesh": ref["mass_mesh_kg"], "ccx_total_effective_mass_xyz": ref["mass_ccx_kg"]},
        "flexible_hz": ref["flexible_hz"],
        "coarse_flexible_hz": coarse["flexible_hz"],
        "rel_change": rc,
        "max_abs_rel_change_first6": round(worst6, 6),
        "converged": worst6 <= TOL,
        "rigid_hz_max": max(ref["rigid_hz_max"], coarse["rigid_hz_max"]),
        "element_type": ss.ELEMENT,
        "reference_mesh": {k: ref[k] for k in MESH_KEYS},
        "coarse_mesh": {k: coarse[k] for k in MESH_KEYS},
        "coarser_meshes_before": history,
        "run_seconds": round(ref["run_seconds"] + coarse["run_seconds"], 1),
    }


def solve_design(name, theta, magnets, h_ref, log, use_cache=True):
    """A five-parameter stage of docs/design-notes.md section 3."""
    stage = ss.Stage(theta, magnets)
    r = converge(name, stage.solid(), stage_key(stage), stage.closed_form_mass_kg(), h_ref, log, use_cache)
    d = {"name": name, "magnets": magnets, "theta_p_mm": theta}
    d.update(r)
    d["grading"] = (("smallest element h/%g at the magnets' inner edges (x, y = +-90 mm), growth 2" % ss.GRADE)
                    if magnets else "uniform")
    return _ordered(d)


def _ordered(d):
    """The design entry's keys in the order the JSON has always had them."""
    first = ["name", "magnets", "theta_p_mm", "layout", "source", "mass_kg", "flexible_hz", "coarse_flexible_hz",
             "rel_change", "max_abs_rel_change_first6", "converged", "rigid_hz_max", "element_type", "grading"]
    return {k: d[k] for k in first + [k for k in d if k not in first] if k in d}


def grading_text(solid):
    gx, gy = solid.graded_lines(0), solid.graded_lines(1)
    if not (gx or gy):
        return "uniform"
    return ("smallest element h/%g at the block edges inside the plate (x = %s, y = %s mm), growth 2"
            % (ss.GRADE, gx, gy))


def solve_solid(name, solid, cf, h_ref, log, use_cache=True, layout=None, source=None):
    """A general solid (BoxSolid), e.g. an issue-28 Layout or a stage-geometry-boxes/1 file: the
    entry also stores its boxes (and the layout they came from)."""
    r = converge(name, solid, boxes_key(solid), cf, h_ref, log, use_cache)
    d = dict(r, name=name, grading=grading_text(solid), boxes=solid.to_json(ss.MATERIAL_LABELS))
    if layout is not None:
        d["layout"] = layout
    if source is not None:
        d["source"] = source
    return _ordered(d)


def write_json(done, out):
    """The reference file, designs in the order of all_designs()."""
    version = ss.ccx_version()
    for d in done.values():
        d.setdefault("ccx_version", version)
    order = [d[0] for d in all_designs()] + [g.name for g in general_designs()]
    data = {
        "description": "Free-free modes of the stage (docs/design-notes.md sec. 3) from an independent CalculiX solid "
                       "model: structured 20-node hexahedra conforming to every face, magnets (case 2) as "
                       "elastic NdFeB blocks bonded under the plate, ribs continuing below them. flexible_hz: "
                       "first %d flexible modes at the reference mesh (h_mm in-plane and vertical target size, "
                       "at least one element across every member); coarse_flexible_hz: the convergence-check "
                       "mesh, %.1fx coarser in every direction; rel_change = flexible_hz/coarse_flexible_hz - 1 "
                       "(the change of refining to the reference mesh). Designs with `theta_p_mm` are the five-parameter "
                       "stage; designs with `boxes` (issue 28) are general solids given as disjoint boxes "
                       "(format stage-geometry-boxes/1, `layout` the plate/ribs/blocks they came from), "
                       "graded towards the edges of blocks of another material." % (N_FLEX, REFINE),
        "generator_command": "python3 scripts/solid-reference/run_reference.py --fresh --no-cache",
        "seed": SEED,
        "lhs": "Latin hypercube of %d points over bounds %s (t_b, w_e, s, w_i, h_r in mm), random.Random(%d), "
               "rounded to 0.001 mm, magnets on half of them (random permutation)" % (N_LHS, BOUNDS, SEED),
        "date": datetime.date.today().isoformat(),
        "ccx_version": version,
        "ccx_solver": "SPOOLES + ARPACK (shift-invert, sigma = 1 (rad/s)^2), single-threaded",
        "element_type": ss.ELEMENT,
        "units": "mm, N, t, s in the deck; Hz, kg, mm here",
        "materials": {"AL6061": {"E_Pa": 68.9e9, "nu": 0.33, "rho_kg_m3": 2700},
                      "NDFEB": {"E_Pa": 160e9, "nu": 0.24, "rho_kg_m3": 7500}},
        "convergence_target": "max |rel_change| over the first 6 flexible modes <= %g" % TOL,
        "rigid_mode_threshold_hz": ss.RIGID_HZ_MAX,
        "designs": sorted(done.values(), key=lambda d: order.index(d["name"]) if d["name"] in order else 999),
    }
    os.makedirs(os.path.dirname(out), exist_ok=True)
    tmp = out + ".tmp"
    with open(tmp, "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
    os.replace(tmp, out)


def geometry_design(path, name=None):
    """A design read from a geometry file (`optimizer modes --geometry FILE.json`): (name, solid,
    closed-form mass = the file's `mass_kg`, the exporter's own closed form, else the boxes')."""
    with open(path) as f:
        data = json.load(f)
    solid = ss.BoxSolid.from_json(data)
    name = name or solid.name
    solid.name = name
    return name, solid, data.get("mass_kg", solid.mass_kg())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="", help="comma-separated design names")
    ap.add_argument("--fresh", action="store_true", help="recompute designs already in the JSON")
    ap.add_argument("--h", type=float, default=H_REF, help="reference mesh size (mm)")
    ap.add_argument("--out", default=OUT)
    ap.add_argument("--no-cache", action="store_true", help="do not reuse per-mesh results from out/")
    ap.add_argument("--geometry", action="append", default=[], metavar="NAME=FILE.json",
                    help="also solve the solid of a stage-geometry-boxes/1 file under NAME (repeatable)")
    ap.add_argument("--h-min", type=float, default=H_MIN,
                    help="never refine below this mesh size (mm); a design stopped by it is recorded "
                         "with converged = false")
    args = ap.parse_args()
    H_MIN_MM[0] = args.h_min
    # (name, thunk returning the entry)
    jobs = [(name, lambda n=name, t=theta, m=magnets: solve_design(n, t, m, args.h, log, not args.no_cache))
            for name, theta, magnets in all_designs()]
    for g in general_designs():
        jobs.append((g.name, lambda g=g: solve_solid(g.name, g.solid(), g.closed_form_mass_kg(), args.h, log,
                                                   not args.no_cache, layout=g.describe())))
    for spec in args.geometry:
        name, _, path = spec.rpartition("=")
        name, solid, cf = geometry_design(path, name or None)
        jobs.append((name, lambda n=name, s=solid, c=cf, p=path: solve_solid(
            n, s, c, args.h, log, not args.no_cache, source=os.path.relpath(os.path.abspath(p), ROOT))))
    if args.only:
        want = args.only.split(",")
        unknown = set(want) - {j[0] for j in jobs}
        if unknown:
            sys.exit("unknown designs: %s" % sorted(unknown))
        by_name = dict(jobs)
        jobs = [(n, by_name[n]) for n in want]      # in the order given
    data = {"designs": []}
    if os.path.exists(args.out) and not args.fresh:
        with open(args.out) as f:
            data = json.load(f)
    done = {d["name"]: d for d in data.get("designs", [])}

    def log(msg):
        print(msg, flush=True)

    for name, solve in jobs:
        if name in done and not args.fresh:
            log("  %-22s already in %s (use --fresh to recompute)" % (name, os.path.relpath(args.out, ROOT)))
            continue
        done[name] = solve()
        write_json(done, args.out)
    write_json(done, args.out)


if __name__ == "__main__":
    main()
