#!/usr/bin/env python3
"""A stage our FE cannot build, solved by CalculiX: a 400 x 250 mm rectangular aluminium plate with ribs.

Regenerates the committed fixture of the modal-model import (modal-import/tests/fixtures/ribbed-plate/):

    python3 scripts/external-modes/ribbed_plate.py [--out DIR] [--h MM] [--modes N]

Python 3 standard library only. Writes DIR/ribbed_plate.inp (the CalculiX deck), runs `ccx` (Debian
package calculix-ccx) single-threaded, and keeps DIR/ribbed_plate.frd (ASCII results: nodes, elements,
eigenfrequencies, mode shapes of the top-surface node set NTOP), the deck and DIR/reference.json (the
closed-form mass, centre of mass and inertia of the solid, ccx's eigenfrequencies from the .dat file and
its total effective mass). DIR/ribbed_plate.toml, the modal-model file the optimizer reads, is written by
hand and committed next to them.

The stage: plate 400 x 250 x 3 mm, top face z = 0 (the plate occupies -3 <= z <= 0); ribs 2.5 mm wide and
20 mm tall below it (-23 <= z <= -3): a perimeter rib (outer face flush with the plate edge), three
transverse ribs centred on x = -100, 0, 100 mm and one longitudinal rib on y = 0, edge to edge.
Our parametric FE family is a square plate with a 4 x 4 rib grid: this rectangle with a 4 x 2 rib
pattern is outside it. 6061-T6: E = 68.9 GPa, nu = 0.33, rho = 2700 kg/m^3. Deck units mm, N, t, s.
Element C3D20R (20-node brick, reduced integration), one element through the plate, two through the rib
height, one across a rib, in-plane size about --h (default 20 mm). Free-free *FREQUENCY, no supports:
6 rigid modes (~0 Hz) and the flexible ones.
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time

LX, LY = 400.0, 250.0   # plate, mm
T_PLATE = 3.0
RIB_W, RIB_H = 2.5, 20.0
RIBS_X = (-100.0, 0.0, 100.0)   # transverse ribs (running along y), centred on these x
RIBS_Y = (0.0,)                 # longitudinal ribs (running along x), centred on these y
E_MPA, NU, RHO_T_MM3 = 68900.0, 0.33, 2.7e-9

# C3D20 node order (CalculiX / Abaqus), as offsets on the doubled grid of one cell
HEX20 = [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0), (0, 0, 2), (2, 0, 2), (2, 2, 2), (0, 2, 2),
         (1, 0, 0), (2, 1, 0), (1, 2, 0), (0, 1, 0), (1, 0, 2), (2, 1, 2), (1, 2, 2), (0, 1, 2),
         (0, 0, 1), (2, 0, 1), (2, 2, 1), (0, 2, 1)]


def dedupe(values, tol=1e-9):
    out = []
    for v in sorted(values):
        if not out or v - out[-1] > tol:
            out.append(v)
    return out


def subdivide(lines, h):
    pts = [lines[0]]
    for a, b in zip(lines[:-1], lines[1:]):
        n = max(1, int(math.ceil((b - a) / h - 1e-9)))
        pts += [a + (b - a) * k / n for k in range(1, n)] + [b]
    return dedupe(pts)


def in_rib(x, y):
    hw = RIB_W / 2
    if abs(x) > LX / 2 - RIB_W or abs(y) > LY / 2 - RIB_W:
        return True
    return any(abs(x - c) < hw for c in RIBS_X) or any(abs(y - c) < hw for c in RIBS_Y)


def classify(x, y, z):
    if -T_PLATE < z < 0:
        return True
    if -T_PLATE - RIB_H < z < -T_PLATE:
        return in_rib(x, y)
    return False


def build(h):
    hw = RIB_W / 2
    xl = [-LX / 2, -LX / 2 + RIB_W, LX / 2 - RIB_W, LX / 2] + [c + s * hw for c in RIBS_X for s in (-1, 1)]
    yl = [-LY / 2, -LY / 2 + RIB_W, LY / 2 - RIB_W, LY / 2] + [c + s * hw for c in RIBS_Y for s in (-1, 1)]
    xs, ys = subdivide(dedupe(xl), h), subdivide(dedupe(yl), h)
    zs = [-T_PLATE - RIB_H, -T_PLATE - RIB_H / 2, -T_PLATE, 0.0]

    def doubled(v):
        d = []
        for a, b in zip(v[:-1], v[1:]):
            d += [a, 0.5 * (a + b)]
        return d + [v[-1]]
    X, Y, Z = doubled(xs), doubled(ys), doubled(zs)
    node_id, coords, elements = {}, [], []
    mass = 0.0
    first = [0.0, 0.0, 0.0]
    second = [[0.0] * 3 for _ in range(3)]   # integral of rho x_i x_j dV
    for k in range(len(zs) - 1):
        for j in range(len(ys) - 1):
            for i in range(len(xs) - 1):
                lo = (xs[i], ys[j], zs[k])
                hi = (xs[i + 1], ys[j + 1], zs[k + 1])
                c = [0.5 * (a + b) for a, b in zip(lo, hi)]
                if not classify(*c):
                    continue
                nodes = []
                for (a, b, cc) in HEX20:
                    key = (2 * i + a, 2 * j + b, 2 * k + cc)
                    nid = node_id.get(key)
                    if nid is None:
                        coords.append((X[key[0]], Y[key[1]], Z[key[2]]))
                        nid = len(coords)
                        node_id[key] = nid
                    nodes.append(nid)
                elements.append(nodes)
                # exact moments of a homogeneous box
                d = [b - a for a, b in zip(lo, hi)]
                m = RHO_T_MM3 * d[0] * d[1] * d[2]
                mass += m
                for p in range(3):
                    first[p] += m * c[p]
                    for q in range(3):
                        if p == q:
                            second[p][q] += m * (c[p] ** 2 + d[p] ** 2 / 12.0)
                        else:
                            second[p][q] += m * c[p] * c[q]
    com = [f / mass for f in first]
    # inertia about axes through the centre of mass
    s = [[second[p][q] - mass * com[p] * com[q] for q in range(3)] for p in range(3)]
    ixx = s[1][1] + s[2][2]
    iyy = s[0][0] + s[2][2]
    top = [n + 1 for n, (x, y, z) in enumerate(coords) if abs(z) < 1e-9]
    return coords, elements, top, {
        "mass_kg": mass * 1e3,
        "com_m": [v * 1e-3 for v in com],
        # t mm^2 -> kg m^2
        "ixx_kg_m2": ixx * 1e3 * 1e-6,
        "iyy_kg_m2": iyy * 1e3 * 1e-6,
        "elements": len(elements),
        "nodes": len(coords),
        "top_nodes": len(top),
    }


def write_inp(path, coords, elements, top, n_modes):
    with open(path, "w") as f:
        f.write("** 400 x 250 mm ribbed plate, generated by scripts/external-modes/ribbed_plate.py\n")
        f.write("** units mm, N, t, s\n*NODE, NSET=NALL\n")
        for n, (x, y, z) in enumerate(coords, 1):
            f.write("%d, %.12g, %.12g, %.12g\n" % (n, x, y, z))
        f.write("*ELEMENT, TYPE=C3D20R, ELSET=EALL\n")
        for e, nodes in enumerate(elements, 1):
            f.write("%d, %s,\n%s\n" % (e, ", ".join(map(str, nodes[:15])), ", ".join(map(str, nodes[15:]))))
        f.write("*NSET, NSET=NTOP\n")
        for i in range(0, len(top), 12):
            f.write(", ".join(map(str, top[i:i + 12])) + ",\n")
        f.write("*MATERIAL, NAME=AL6061\n*ELASTIC\n%.10g, %.10g\n*DENSITY\n%.10g\n" % (E_MPA, NU, RHO_T_MM3))
        f.write("*SOLID SECTION, ELSET=EALL, MATERIAL=AL6061\n")
        f.write("*STEP\n*FREQUENCY, SOLVER=SPOOLES\n%d\n*NODE FILE, NSET=NTOP\nU\n*END STEP\n" % n_modes)


def parse_dat(text):
    i = text.find("E I G E N V A L U E   O U T P U T")
    if i < 0:
        raise RuntimeError("no eigenvalue output in .dat")
    lam, started = [], False
    for line in text[i:].splitlines()[1:]:
        toks = line.split()
        if len(toks) >= 3 and toks[0].isdigit():
            lam.append(float(toks[1]))
            started = True
        elif started and toks:
            break
    total = None
    j = text.find("T O T A L   E F F E C T I V E   M A S S")
    if j >= 0:
        for line in text[j:].splitlines()[1:]:
            toks = line.split()
            if len(toks) == 6:
                try:
                    total = [float(t) for t in toks]
                    break
                except ValueError:
                    continue
    return lam, total


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    default_out = os.path.join(here, "..", "..", "modal-import", "tests", "fixtures", "ribbed-plate")
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=default_out)
    ap.add_argument("--h", type=float, default=20.0, help="in-plane element size, mm")
    ap.add_argument("--modes", type=int, default=18, help="modes asked of ccx (6 rigid + flexible)")
    ap.add_argument("--keep", action="store_true", help="keep ccx's other output files")
    args = ap.parse_args()
    if shutil.which("ccx") is None:
        sys.exit("ccx not found: apt-get install calculix-ccx")
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    coords, elements, top, ref = build(args.h)
    job = "ribbed_plate"
    work = os.path.join(out, "ccx-work")
    os.makedirs(work, exist_ok=True)
    write_inp(os.path.join(work, job + ".inp"), coords, elements, top, args.modes)
    env = dict(os.environ, OMP_NUM_THREADS="1", CCX_NPROC_STIFFNESS="1", CCX_NPROC_EQUATION_SOLVER="1",
               CCX_NPROC_RESULTS="1")
    t0 = time.time()
    p = subprocess.run(["nice", "-n", "5", "ccx", "-i", job], cwd=work, env=env, capture_output=True, text=True)
    seconds = time.time() - t0
    if p.returncode != 0 or "*ERROR" in p.stdout:
        sys.exit("ccx failed (rc %d):\n%s" % (p.returncode, p.stdout[-3000:]))
    with open(os.path.join(work, job + ".dat")) as f:
        lam, total = parse_dat(f.read())
    hz = [math.copysign(math.sqrt(abs(v)), v) / (2 * math.pi) for v in lam]
    version = subprocess.run(["ccx", "-v"], capture_output=True, text=True).stdout.strip()
    ref.update({
        "ccx_version": version,
        "ccx_seconds": round(seconds, 2),
        "element_size_mm": args.h,
        "ccx_hz": hz,
        # ccx's total effective mass (x, y, z), t -> kg: the six rigid modes carry all of it
        "ccx_total_effective_mass_kg": None if total is None else [v * 1e3 for v in total[:3]],
    })
    shutil.copy(os.path.join(work, job + ".inp"), os.path.join(out, job + ".inp"))
    shutil.copy(os.path.join(work, job + ".frd"), os.path.join(out, job + ".frd"))
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    with open(os.path.join(out, "reference.json"), "w") as f:
        json.dump(ref, f, indent=1)
        f.write("\n")
    print("%d elements, %d nodes (%d on top), %.1f s in ccx" % (ref["elements"], ref["nodes"], ref["top_nodes"], seconds))
    print("mass %.6f kg, ccx total effective mass %s" % (ref["mass_kg"], ref["ccx_total_effective_mass_kg"]))
    print("frequencies [Hz]: " + ", ".join("%.2f" % f for f in hz))


if __name__ == "__main__":
    main()
