#!/usr/bin/env python3
"""The mass normalization of CalculiX's flexible modes against theory: a free-free aluminium beam.

Regenerates modal-import/tests/fixtures/free-beam/ (free_beam.frd, reference.json):

    python3 scripts/external-modes/free_beam.py [--out DIR]

A 400 x 20 x 10 mm beam (x along the length, bending in z through the 10 mm height), 20 x 2 x 1 C3D20R
bricks, free-free *FREQUENCY, 10 modes (6 rigid + 4 flexible), the displacements of every node.
Euler-Bernoulli: f_1 = (4.730041^2 / (2 pi L^2)) sqrt(E I / (rho A)), and the mass-normalized mode shape
(phi^T M phi = 1) has |phi(end)| = 2 / sqrt(m) (the classic free-free shape normalized to
int_0^L W^2 dx = L is 2 at both ends). The test compares CalculiX's mode, as the import normalizes it,
with both. Python 3 standard library only; ccx from Debian's calculix-ccx.
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ribbed_plate import E_MPA, NU, RHO_T_MM3, parse_dat  # noqa: E402
from stage_solid import HEX20, write_hex20, write_nodes  # noqa: E402  (on the path through ribbed_plate)

L, B, H = 400.0, 20.0, 10.0
NX, NY, NZ = 20, 2, 1


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(here, "..", "..", "modal-import", "tests", "fixtures", "free-beam"))
    args = ap.parse_args()
    if shutil.which("ccx") is None:
        sys.exit("ccx not found: apt-get install calculix-ccx")
    out = os.path.abspath(args.out)
    work = os.path.join(out, "ccx-work")
    os.makedirs(work, exist_ok=True)
    node_id, coords, elements = {}, [], []
    for k in range(NZ):
        for j in range(NY):
            for i in range(NX):
                nodes = []
                for (a, b, c) in HEX20:
                    key = (2 * i + a, 2 * j + b, 2 * k + c)
                    if key not in node_id:
                        coords.append((L * key[0] / (2 * NX), B * key[1] / (2 * NY), H * key[2] / (2 * NZ)))
                        node_id[key] = len(coords)
                    nodes.append(node_id[key])
                elements.append(nodes)
    job = "free_beam"
    with open(os.path.join(work, job + ".inp"), "w") as f:
        f.write("** free-free beam 400 x 20 x 10 mm, scripts/external-modes/free_beam.py; mm, N, t, s\n*NODE\n")
        write_nodes(f, coords)
        f.write("*ELEMENT, TYPE=C3D20R, ELSET=EALL\n")
        for e, nodes in enumerate(elements, 1):
            write_hex20(f, e, nodes)
        f.write("*MATERIAL, NAME=AL\n*ELASTIC\n%.10g, %.10g\n*DENSITY\n%.10g\n" % (E_MPA, NU, RHO_T_MM3))
        f.write("*SOLID SECTION, ELSET=EALL, MATERIAL=AL\n")
        f.write("*STEP\n*FREQUENCY, SOLVER=SPOOLES\n10\n*NODE FILE\nU\n*END STEP\n")
    env = dict(os.environ, OMP_NUM_THREADS="1", CCX_NPROC_STIFFNESS="1", CCX_NPROC_EQUATION_SOLVER="1")
    p = subprocess.run(["ccx", "-i", job], cwd=work, env=env, capture_output=True, text=True)
    if p.returncode != 0 or "*ERROR" in p.stdout:
        sys.exit("ccx failed (rc %d):\n%s" % (p.returncode, p.stdout[-3000:]))
    with open(os.path.join(work, job + ".dat")) as f:
        lam, total = parse_dat(f.read())
    hz = [math.copysign(math.sqrt(abs(v)), v) / (2 * math.pi) for v in lam]
    mass_t = RHO_T_MM3 * L * B * H
    inertia = B * H ** 3 / 12.0
    f1 = 4.730041 ** 2 / (2 * math.pi * L ** 2) * math.sqrt(E_MPA * inertia / (RHO_T_MM3 * B * H))
    shutil.copy(os.path.join(work, job + ".frd"), os.path.join(out, job + ".frd"))
    shutil.rmtree(work, ignore_errors=True)
    ref = {
        "mass_kg": mass_t * 1e3,
        "euler_bernoulli_f1_hz": f1,
        "tip_amplitude_times_sqrt_mass": 2.0,
        "ccx_hz": hz,
        "ccx_total_effective_mass_kg": None if total is None else [v * 1e3 for v in total[:3]],
    }
    with open(os.path.join(out, "reference.json"), "w") as f:
        json.dump(ref, f, indent=1)
        f.write("\n")
    print("mass %.6f kg; ccx f = %s Hz; Euler-Bernoulli f1 = %.3f Hz" % (ref["mass_kg"], ", ".join("%.2f" % v for v in hz), f1))


if __name__ == "__main__":
    main()
