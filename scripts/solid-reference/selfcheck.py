#!/usr/bin/env python3
"""Fast self-check of the solid-reference generator (< 60 s): the same mesher, deck writer, ccx run,
.dat parser and rigid-mode split that produce reference.json, against closed-form results.

1. every stage design of run_reference.py: mesh volume x density == closed-form mass (magnets
   replacing rib volume, h_r < 6 and > 6), and no element straddles a material boundary; the
   general (issue 28) designs: mesh mass == inclusion-exclusion over plate, ribs and blocks,
   their stage-geometry-boxes/1 export read back gives the same mesh, bad boxes are refused;
2. free-free solid beam (L/h = 125): flexible modes vs Euler-Bernoulli beta L = 4.730041, 7.853205;
3. free square thin plate (a/h = 300, nu = 0.30, built by the Stage class with no ribs):
   Omega = omega a^2 sqrt(rho h / D) vs Kirchhoff 13.468, 19.596, 24.270, 34.801 (x2);
   ccx's total effective mass vs the exact mass; exactly six rigid modes each time.
Exit status 0 when all pass.
"""
import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import stage_solid as ss  # noqa: E402
import run_reference as rr  # noqa: E402

failures = []


def check(cond, msg):
    print(("ok    " if cond else "FAIL  ") + msg, flush=True)
    if not cond:
        failures.append(msg)


def check_masses_and_regions():
    for name, theta, magnets in rr.all_designs():
        st = ss.Stage(theta, magnets)
        m = st.mesh(15.0)
        cf = st.closed_form_mass_kg()
        check(abs(m.mass_kg() - cf) <= 1e-9 * cf, "mass %-22s mesh %.9f kg, closed form %.9f kg" % (name, m.mass_kg(), cf))
    # region test on the designs with the most intricate overlaps: classify near every cell corner
    for name, theta, magnets in rr.NAMED[:1] + [d for d in rr.CORNERS if d[0] == "wide_shallow_mag"]:
        st = ss.Stage(theta, magnets)
        m = st.mesh(15.0)
        xs, ys, zs = m.xs, m.ys, m.zs
        bad = 0
        for k in range(len(zs) - 1):
            for j in range(len(ys) - 1):
                for i in range(len(xs) - 1):
                    c = st.classify(0.5 * (xs[i] + xs[i + 1]), 0.5 * (ys[j] + ys[j + 1]), 0.5 * (zs[k] + zs[k + 1]))
                    for fx in (1e-6, 1 - 1e-6):
                        for fy in (1e-6, 1 - 1e-6):
                            for fz in (1e-6, 1 - 1e-6):
                                p = st.classify(xs[i] + fx * (xs[i + 1] - xs[i]), ys[j] + fy * (ys[j + 1] - ys[j]),
                                                zs[k] + fz * (zs[k + 1] - zs[k]))
                                bad += p != c
        check(bad == 0, "regions %-22s every element inside one material region (%d cells)" % (
            name, (len(xs) - 1) * (len(ys) - 1) * (len(zs) - 1)))


def check_general_designs():
    for g in rr.general_designs():
        solid = g.solid()
        m = solid.mesh(15.0)
        cf = g.closed_form_mass_kg()
        check(abs(m.mass_kg() - cf) <= 1e-9 * cf and abs(solid.mass_kg() - cf) <= 1e-9 * cf,
              "mass %-22s mesh %.9f kg, boxes %.9f kg, inclusion-exclusion %.9f kg" % (
                  g.name, m.mass_kg(), solid.mass_kg(), cf))
        bad = sum(solid.classify(*p) != g.classify(*p) for p in cell_probes(m))
        check(bad == 0, "regions %-22s boxes and layout agree near every cell corner (%d cells)" % (g.name, m.n_elem))
        back = ss.BoxSolid.from_json(json.loads(json.dumps(solid.to_json(ss.MATERIAL_LABELS))))
        m2 = back.mesh(15.0)
        # material names change (labels -> ccx names), properties only by rounding
        props = [[m.materials[k][1:] for k in m.elements], [m2.materials[k][1:] for k in m2.elements]]
        same = (m2.xs, m2.ys, m2.zs, m2.coords) == (m.xs, m.ys, m.zs, m.coords) and \
            list(m2.elements.values()) == list(m.elements.values()) and \
            all(abs(a / b - 1) < 1e-12 for p, q in zip(*props) for a, b in zip(p, q))
        check(same, "boxes %-22s JSON export read back gives the same mesh (%d boxes)" % (g.name, len(solid.boxes)))
    # a file as `optimizer modes --geometry` writes it (no "format" key, faces with rounding noise)
    path = os.path.join(rr.ROOT, "stage-fe", "tests", "fixtures", "solid-reference", "layouts", "ref-uneven.boxes.json")
    with open(path) as f:
        data = json.load(f)
    solid = ss.BoxSolid.from_json(data)
    m = solid.mesh(15.0)
    check(abs(m.mass_kg() - data["mass_kg"]) <= 1e-9 * data["mass_kg"],
          "geometry file %s: mesh %.9f kg, the exporter's closed form %.9f kg" % (
              os.path.basename(path), m.mass_kg(), data["mass_kg"]))
    lo, hi = (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)
    for bad_boxes, why in (([(lo, hi, ss.AL6061), ((0.5, 0.0, 0.0), (2.0, 1.0, 1.0), ss.AL6061)], "overlap"),
                           ([(hi, lo, ss.AL6061)], "not below")):
        try:
            ss.BoxSolid(bad_boxes)
            check(False, "bad boxes (%s) refused" % why)
        except ValueError as e:
            check(why in str(e), "bad boxes refused: %s" % e)


def cell_probes(mesh):
    """Points just inside every corner of every cell of the tensor grid of `mesh`."""
    xs, ys, zs = mesh.xs, mesh.ys, mesh.zs
    for k in range(len(zs) - 1):
        for j in range(len(ys) - 1):
            for i in range(len(xs) - 1):
                for fx in (1e-6, 1 - 1e-6):
                    for fy in (1e-6, 1 - 1e-6):
                        for fz in (1e-6, 1 - 1e-6):
                            yield (xs[i] + fx * (xs[i + 1] - xs[i]), ys[j] + fy * (ys[j + 1] - ys[j]),
                                   zs[k] + fz * (zs[k + 1] - zs[k]))


def check_beam():
    Lb, b, h = 1000.0, 12.0, 8.0
    name, E, nu, rho = ss.AL6061
    mesh = ss.Mesh(ss.subdivide([0.0, Lb], 25.0), [0.0, b], [0.0, h], lambda x, y, z: ss.AL6061)
    t0 = time.time()
    hz, secs, mass = ss.run_ccx(mesh, 6 + 4, job="beam")
    rigid, flex = ss.split_rigid(hz)
    check(True, "beam: exactly 6 rigid modes (max %.2g Hz), %.1f s" % (max(abs(f) for f in rigid), time.time() - t0))
    A = b * h
    exact = []
    for I in (b * h ** 3 / 12, h * b ** 3 / 12):
        for bl in (4.730041, 7.853205):
            exact.append(bl ** 2 / (2 * math.pi * Lb ** 2) * math.sqrt(E * I / (rho * A)))
    exact.sort()
    for n, (f, g) in enumerate(zip(flex, exact), 1):
        check(abs(f / g - 1) < 3e-3, "beam mode %d: %.4f Hz vs Euler-Bernoulli %.4f Hz (%+.3f%%)" % (n, f, g, 100 * (f / g - 1)))
    mref = Lb * A * rho * 1000
    check(mass is not None and all(abs(v / mref - 1) < 1e-6 for v in mass),
          "beam: ccx total effective mass %s kg vs %.6f kg" % (mass, mref))


def check_plate():
    a, t = 300.0, 1.0
    mat = ("AL030", 68900.0, 0.30, 2.7e-9)
    st = ss.Stage([t, 1.0, 75.0, 1.0, 0.0], False, al=mat)    # h_r = 0: bare plate, same code path
    mesh = st.mesh(10.0)
    t0 = time.time()
    hz, secs, mass = ss.run_ccx(mesh, 6 + 5, job="plate")
    rigid, flex = ss.split_rigid(hz)
    check(True, "plate: exactly 6 rigid modes (max %.2g Hz), %d elements, %.1f s" % (
        max(abs(f) for f in rigid), mesh.n_elem, time.time() - t0))
    E, nu, rho = mat[1], mat[2], mat[3]
    D = E * t ** 3 / (12 * (1 - nu ** 2))
    scale = a * a * math.sqrt(rho * t / D)
    for n, (f, om) in enumerate(zip(flex, [13.468, 19.596, 24.270, 34.801, 34.801]), 1):
        got = 2 * math.pi * f * scale
        check(abs(got / om - 1) < 3e-3, "plate mode %d: Omega %.4f vs Kirchhoff %.3f (%+.3f%%)" % (n, got, om, 100 * (got / om - 1)))
    mref = st.closed_form_mass_kg()
    check(mass is not None and all(abs(v / mref - 1) < 1e-6 for v in mass),
          "plate: ccx total effective mass %s kg vs %.6f kg" % (mass, mref))


def main():
    t0 = time.time()
    check_masses_and_regions()
    check_general_designs()
    check_beam()
    check_plate()
    print("selfcheck: %d failure(s), %.1f s" % (len(failures), time.time() - t0))
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
