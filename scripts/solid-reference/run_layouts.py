#!/usr/bin/env python3
"""CalculiX solid references for general stage layouts (issue 28): the instantiated solid as
`optimizer modes --geometry` writes it (disjoint boxes, mm, SI materials), meshed by this directory's
own structured 20-node mesher (stage_solid.Mesh) and solved free-free by ccx.

The geometry is the only thing shared with the Rust model (it is what a user hands another FE code);
mesher, element (C3D20R), grading and eigen-solver are independent.

    python3 scripts/solid-reference/run_layouts.py [--h 8] [--only ref-blocks]

reads stage-fe/tests/fixtures/solid-reference/layouts/<name>.boxes.json and writes
stage-fe/tests/fixtures/solid-reference/layouts.json (rewritten after every design).
"""
import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import stage_solid as ss  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
FIXTURES = os.path.join(ROOT, "stage-fe", "tests", "fixtures", "solid-reference")
DESIGNS = ["ref-rectangular", "ref-uneven", "ref-blocks"]
N_FLEX = 10
SPARE = 2
GRADE = 16   # smallest element h/GRADE at a block's inner edges (re-entrant corner of the plate)


class BoxSolid:
    """The union of disjoint material boxes of a --geometry file."""

    def __init__(self, data):
        self.boxes = data["boxes"]
        self.mass_kg = data["mass_kg"]
        mats = {}
        for b in self.boxes:
            key = (b["e_pa"], b["nu"], b["rho_kg_m3"])
            if key not in mats:
                # deck units: MPa, t/mm^3
                mats[key] = ("M%d" % len(mats), b["e_pa"] * 1e-6, b["nu"], b["rho_kg_m3"] * 1e-12)
            b["_mat"] = mats[key]
        self.lo = [min(b["min_mm"][k] for b in self.boxes) for k in range(3)]
        self.hi = [max(b["max_mm"][k] for b in self.boxes) for k in range(3)]

    def classify(self, x, y, z):
        p = (x, y, z)
        for b in self.boxes:
            if all(b["min_mm"][k] < p[k] < b["max_mm"][k] for k in range(3)):
                return b["_mat"]
        return None

    def lines(self, k):
        return ss.dedupe([b["min_mm"][k] for b in self.boxes] + [b["max_mm"][k] for b in self.boxes])

    def graded(self, k):
        """In-plane lines of the edges of non-structure boxes (blocks) inside the plate: where the
        plate leaves a stiff block along a re-entrant corner."""
        structure = self.boxes[0]["_mat"]
        out = set()
        for b in self.boxes:
            if b["_mat"] is structure:
                continue
            for v in (b["min_mm"][k], b["max_mm"][k]):
                if self.lo[k] + 1e-9 < v < self.hi[k] - 1e-9:
                    out.add(v)
        return sorted(out)

    def mesh(self, h):
        plan = [ss.subdivide(self.lines(k), h, self.graded(k), h / GRADE) for k in range(2)]
        z = ss.subdivide(self.lines(2), h)
        return ss.Mesh(plan[0], plan[1], z, self.classify)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--h", type=float, default=8.0, help="target element size, mm")
    ap.add_argument("--only", default="")
    args = ap.parse_args()
    out_path = os.path.join(FIXTURES, "layouts.json")
    result = {"designs": []}
    if os.path.exists(out_path):
        with open(out_path) as f:
            result = json.load(f)
    only = [n for n in args.only.split(",") if n] or DESIGNS
    for name in only:
        with open(os.path.join(FIXTURES, "layouts", name + ".boxes.json")) as f:
            solid = BoxSolid(json.load(f))
        mesh = solid.mesh(args.h)
        t0 = time.time()
        hz, secs, mass_ccx = ss.run_ccx(mesh, 6 + N_FLEX + SPARE, job=name)
        rigid, flex = ss.split_rigid(hz)
        entry = {
            "name": name,
            "spec": "stage-fe/tests/fixtures/layout/%s.toml" % name,
            "element": ss.ELEMENT,
            "h_mm": args.h,
            "grade": GRADE,
            "nodes": mesh.n_node,
            "elements": mesh.n_elem,
            "mass_kg": {"boxes": solid.mass_kg, "mesh": mesh.mass_kg(), "ccx": mass_ccx},
            "flexible_hz": flex[:N_FLEX],
            "rigid_hz": rigid,
            "run_seconds": secs,
            "ccx_version": ss.ccx_version(),
        }
        print("%s: %d elements, %.0f s, flexible %s" % (name, mesh.n_elem, time.time() - t0,
                                                        ["%.2f" % f for f in flex[:6]]), flush=True)
        result["designs"] = [d for d in result["designs"] if d["name"] != name] + [entry]
        with open(out_path, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
