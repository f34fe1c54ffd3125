#!/usr/bin/env python3
"""Independent solid (3-D elasticity) reference for the stage: CalculiX input generator, runner, parser.

Python standard library only.  Nothing here shares code or assumptions with the Rust FE model:
the stage (docs/design-notes.md sections 3-4) is a union of axis-aligned boxes, meshed by a structured grid of
20-node hexahedra whose grid lines sit on every face of every box, so the meshed volume is the exact
solid and every element lies in exactly one material region.

Units in the CalculiX deck: mm, N, t (tonne), s -> E in MPa, density in t/mm^3, eigenvalues in (rad/s)^2.

Element: C3D20R (20-node brick, reduced 2x2x2 integration).  The stage is made of thin members (1 mm
plates and ribs) with one element across them and in-plane elements 5-10x their thickness.  The fully
integrated C3D20 shear-locks there as soon as the curvature varies along the element: measured on the
case-2 proposed optimum [1, 1, 64.792, 1, 19.488], C3D20 gives f1 = 48.44 / 46.42 Hz at h = 10 / 5 mm
(uniform), C3D20R 46.55 / 45.81 Hz; the converged value is ~44.9 Hz.  The price of C3D20R is its
zero-energy (hourglass) modes; in an assembled mesh they are non-communicating, and every run checks it:
a free-free analysis must give exactly six modes below RIGID_HZ_MAX and the seventh far above
(split_rigid raises otherwise).  The self-check (selfcheck.py) verifies the element against closed-form
free-free beam and free square plate values.

Free-free eigenproblem in ccx: CalculiX's *FREQUENCY step (ARPACK in shift-invert mode) factorizes
K - sigma*M with a fixed shift sigma = 1 (rad/time)^2 (source: arpack.c, "sigma=1." for symmetric
systems), so a singular K (unconstrained body) is fine: K - M is regular and the six rigid modes come
out at |lambda| << 1, i.e. ~0 Hz, possibly with a tiny negative eigenvalue.  The optional lower
frequency on the *FREQUENCY data line only filters the printed/stored modes; it is NOT used as the
shift.  We therefore request 6 + n flexible + spare modes with no lower bound, and identify the rigid
modes ourselves: exactly six must lie below RIGID_HZ_MAX, and the seventh must be far above.
"""
import bisect
import math
import os
import re
import shutil
import subprocess
import tempfile
import time

L = 300.0            # plate side, mm
MAG_SIZE = 60.0      # magnet footprint side, mm
MAG_T = 6.0          # magnet thickness, mm
MAG_IN = L / 2 - MAG_SIZE   # 90: inner edge of the magnet footprint, mm

# materials: name -> (E [MPa], nu, rho [t/mm^3])
AL6061 = ("AL6061", 68900.0, 0.33, 2.7e-9)
NDFEB = ("NDFEB", 160000.0, 0.24, 7.5e-9)
STEEL = ("STEEL", 210000.0, 0.30, 7.85e-9)
# the labels written into a stage-geometry-boxes/1 file
MATERIAL_LABELS = {"AL6061": "6061-T6 aluminium", "NDFEB": "NdFeB", "STEEL": "steel"}

GRADE = 64         # magnet designs: smallest element h/GRADE at the magnets' inner edges
RIGID_HZ_MAX = 1.0   # a mode below this (Hz) is rigid; the first flexible mode of any design is > 10 Hz
ELEMENT = "C3D20R"

# C3D20 node order (CalculiX / Abaqus), as offsets on the doubled grid of one cell
HEX20 = [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0), (0, 0, 2), (2, 0, 2), (2, 2, 2), (0, 2, 2),
         (1, 0, 0), (2, 1, 0), (1, 2, 0), (0, 1, 0), (1, 0, 2), (2, 1, 2), (1, 2, 2), (0, 1, 2),
         (0, 0, 1), (2, 0, 1), (2, 2, 1), (0, 2, 1)]


# ----------------------------------------------------------------------------------------------
# generic structured box-union mesher (the one code path used by the stage and the self-checks)
# ----------------------------------------------------------------------------------------------
def dedupe(values, tol=1e-9):
    out = []
    for v in sorted(values):
        if not out or v - out[-1] > tol:
            out.append(v)
    return out


def subdivide(lines, h, graded=(), h_min=None, growth=2.0, tol=1e-9):
    """Grid lines -> element boundaries.  Every interval is split into max(1, ceil(len/h)) equal parts,
    except that next to a coordinate in `graded` (a singular edge, e.g. a magnet's inner edge, where
    the plate is clamped along a re-entrant corner) the elements grow geometrically from h_min by
    `growth` until they reach the interval's uniform size."""
    def uniform(a, b):
        n = max(1, int(math.ceil((b - a) / h - 1e-9)))
        return [a + (b - a) * k / n for k in range(1, n)]

    def graded_side(length):
        """Sizes from the singular end: h_min, h_min*g, ... while they stay below the remaining
        uniform size; returns the offsets of the graded nodes from the singular end."""
        offs, d, size = [], 0.0, h_min
        while size < h / growth * 1.0001 and d + size + size * growth < length:
            d += size
            offs.append(d)
            size *= growth
        return offs

    pts = [lines[0]]
    for a, b in zip(lines[:-1], lines[1:]):
        ga = h_min is not None and any(abs(a - g) < tol for g in graded)
        gb = h_min is not None and any(abs(b - g) < tol for g in graded)
        length = b - a
        lo = graded_side(length / 2 if (ga and gb) else length) if ga else []
        hi = graded_side(length / 2 if (ga and gb) else length) if gb else []
        a2 = a + (lo[-1] if lo else 0.0)
        b2 = b - (hi[-1] if hi else 0.0)
        inner = [a + o for o in lo] + ([a2] if False else []) + uniform(a2, b2) + [b - o for o in reversed(hi)]
        pts += inner + [b]
    return dedupe(pts, tol)

def doubled(v):
    """Grid lines -> the doubled grid of a hex20 mesh (corner and mid-edge positions)."""
    d = []
    for a, b in zip(v[:-1], v[1:]):
        d += [a, 0.5 * (a + b)]
    return d + [v[-1]]


def hex20_nodes(i, j, k, grid, node_id, coords):
    """The 20 node ids (from 1) of cell (i, j, k) of the doubled `grid` (X, Y, Z); nodes not yet in
    `node_id` (doubled-grid index -> id) are appended to `coords`."""
    X, Y, Z = grid
    nodes = []
    for (a, b, c) in HEX20:
        key = (2 * i + a, 2 * j + b, 2 * k + c)
        nid = node_id.get(key)
        if nid is None:
            coords.append((X[key[0]], Y[key[1]], Z[key[2]]))
            nid = len(coords)
            node_id[key] = nid
        nodes.append(nid)
    return nodes


def write_nodes(f, coords):
    """The node lines of a CalculiX/Abaqus *NODE block (ids from 1)."""
    for n, (x, y, z) in enumerate(coords, 1):
        f.write("%d, %.12g, %.12g, %.12g\n" % (n, x, y, z))


def write_hex20(f, eid, nodes):
    """One 20-node element line of a CalculiX/Abaqus *ELEMENT block (15 nodes, then the last 5)."""
    f.write("%d, %s,\n%s\n" % (eid, ", ".join(map(str, nodes[:15])), ", ".join(map(str, nodes[15:]))))


class Mesh:
    """Structured hex20 mesh of the cells of a tensor grid that `classify` assigns to a material."""

    def __init__(self, xs, ys, zs, classify):
        self.xs, self.ys, self.zs = xs, ys, zs
        node_id = {}
        self.coords = []          # node coordinates, index = id - 1
        self.elements = {}        # material name -> list of (eid, [20 node ids])
        self.volume = {}          # material name -> sum of element volumes (mm^3)
        self.n_elem = 0
        self.materials = {}       # material name -> (name, E, nu, rho)
        grid = doubled(xs), doubled(ys), doubled(zs)
        eid = 0
        for k in range(len(zs) - 1):
            cz = 0.5 * (zs[k] + zs[k + 1])
            dz = zs[k + 1] - zs[k]
            for j in range(len(ys) - 1):
                cy = 0.5 * (ys[j] + ys[j + 1])
                dy = ys[j + 1] - ys[j]
                for i in range(len(xs) - 1):
                    cx = 0.5 * (xs[i] + xs[i + 1])
                    mat = classify(cx, cy, cz)
                    if mat is None:
                        continue
                    nodes = hex20_nodes(i, j, k, grid, node_id, self.coords)
                    eid += 1
                    self.elements.setdefault(mat[0], []).append((eid, nodes))
                    self.volume[mat[0]] = self.volume.get(mat[0], 0.0) + (xs[i + 1] - xs[i]) * dy * dz
                    self.materials[mat[0]] = mat
        self.n_elem = eid
        self.n_node = len(self.coords)

    def mass_kg(self):
        # volume mm^3 * rho t/mm^3 = t; *1000 -> kg
        return sum(self.volume[m] * self.materials[m][3] for m in self.volume) * 1000.0

    def write_inp(self, path, n_modes, title="stage"):
        with open(path, "w") as f:
            f.write("** %s\n** generated by scripts/solid-reference/stage_solid.py; units mm, N, t, s\n" % title)
            f.write("*NODE, NSET=NALL\n")
            write_nodes(f, self.coords)
            for m, elems in self.elements.items():
                f.write("*ELEMENT, TYPE=%s, ELSET=E%s\n" % (ELEMENT, m))
                for eid, nodes in elems:
                    write_hex20(f, eid, nodes)
            for m in self.elements:
                name, E, nu, rho = self.materials[m]
                f.write("*MATERIAL, NAME=%s\n*ELASTIC\n%.10g, %.10g\n*DENSITY\n%.10g\n" % (name, E, nu, rho))
                f.write("*SOLID SECTION, ELSET=E%s, MATERIAL=%s\n" % (m, name))
            f.write("*STEP\n*FREQUENCY, SOLVER=SPOOLES\n%d\n*END STEP\n" % n_modes)


# ----------------------------------------------------------------------------------------------
# a solid given as disjoint boxes (the stage-geometry-boxes/1 format of `optimizer modes --geometry`)
# ----------------------------------------------------------------------------------------------
BOXES_FORMAT = "stage-geometry-boxes/1"


def merge_cells(xs, ys, zs, classify):
    """Disjoint boxes [(min, max, material)] covering the cells of the tensor grid xs x ys x zs that
    `classify` (at the cell centre) assigns to a material: greedy runs along x, then y, then z of
    cells of one material, so every box face lies on a grid line."""
    nx, ny, nz = len(xs) - 1, len(ys) - 1, len(zs) - 1
    mat = {}
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                m = classify(0.5 * (xs[i] + xs[i + 1]), 0.5 * (ys[j] + ys[j + 1]), 0.5 * (zs[k] + zs[k + 1]))
                if m is not None:
                    mat[i, j, k] = m
    boxes = []
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                m = mat.get((i, j, k))
                if m is None:
                    continue
                i1 = i + 1
                while mat.get((i1, j, k)) == m:
                    i1 += 1
                j1 = j + 1
                while all(mat.get((a, j1, k)) == m for a in range(i, i1)):
                    j1 += 1
                k1 = k + 1
                while all(mat.get((a, b, k1)) == m for a in range(i, i1) for b in range(j, j1)):
                    k1 += 1
                for c in range(k, k1):
                    for b in range(j, j1):
                        for a in range(i, i1):
                            del mat[a, b, c]
                boxes.append(((xs[i], ys[j], zs[k]), (xs[i1], ys[j1], zs[k1]), m))
    return boxes


def box_volume(lo, hi):
    return (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2])


def box_intersection(a, b):
    """The intersection (lo, hi) of two boxes (lo, hi), or None when it has no volume."""
    lo = tuple(max(p, q) for p, q in zip(a[0], b[0]))
    hi = tuple(min(p, q) for p, q in zip(a[1], b[1]))
    return (lo, hi) if all(h > l for l, h in zip(lo, hi)) else None


def union_volume(boxes):
    """Volume of a union of (lo, hi) boxes by inclusion-exclusion over the intersecting subsets
    (independent of the grid: the closed form the mesh volume is checked against)."""
    def grow(inter, start, sign):
        total = 0.0
        for n in range(start, len(boxes)):
            b = box_intersection(inter, boxes[n])
            if b is not None:
                total += sign * box_volume(*b) + grow(b, n + 1, -sign)
        return total
    everything = ((-math.inf,) * 3, (math.inf,) * 3)
    return grow(everything, 0, 1.0)


def ccx_material_name(label):
    """A CalculiX material / element-set name from a material label ("6061-T6 aluminium" -> AL6061...)."""
    name = re.sub(r"[^A-Za-z0-9]", "", label).upper()[:60]
    if not name:
        raise ValueError("material label %r has no letters or digits" % label)
    return name


class BoxSolid:
    """A union of disjoint axis-aligned boxes, each of one material (name, E MPa, nu, rho t/mm^3).
    Meshed on the tensor grid of all box faces, so the mesh volume is the boxes' volume exactly."""

    def __init__(self, boxes, name="solid"):
        self.name = name
        self.boxes = [(tuple(float(v) for v in lo), tuple(float(v) for v in hi), tuple(m)) for lo, hi, m in boxes]
        if not self.boxes:
            raise ValueError("%s: no boxes" % name)
        by_name = {}
        for n, (lo, hi, m) in enumerate(self.boxes):
            if not all(h > l for l, h in zip(lo, hi)):
                raise ValueError("%s: box %d has min %s not below max %s" % (name, n, lo, hi))
            if by_name.setdefault(m[0], m) != m:
                raise ValueError("%s: material %s with two sets of properties" % (name, m[0]))
        for a in range(len(self.boxes)):
            for b in range(a + 1, len(self.boxes)):
                if box_intersection(self.boxes[a][:2], self.boxes[b][:2]) is not None:
                    raise ValueError("%s: boxes %d and %d overlap" % (name, a, b))
        self.lines = [dedupe([c[0][d] for c in self.boxes] + [c[1][d] for c in self.boxes]) for d in range(3)]
        self._cell_material = {}
        for lo, hi, m in self.boxes:
            rng = [range(self._line_index(d, lo[d]), self._line_index(d, hi[d])) for d in range(3)]
            for i in rng[0]:
                for j in rng[1]:
                    for k in rng[2]:
                        self._cell_material[i, j, k] = m

    def _line_index(self, d, v, tol=1e-9):
        """Index of the grid line at v along axis d (faces written with rounding noise, e.g.
        -13.000000000000002 next to -13.0, are one line: `dedupe` merged them)."""
        i = bisect.bisect_left(self.lines[d], v - tol)
        if i == len(self.lines[d]) or abs(self.lines[d][i] - v) > tol:
            raise ValueError("%s: no grid line at %r" % (self.name, v))
        return i

    @classmethod
    def from_json(cls, data):
        """From a geometry document (dict) as `optimizer modes --geometry` writes it: "boxes"
        (min_mm, max_mm, material, rho_kg_m3, e_pa, nu), "units" mm, optionally "format"
        (stage-geometry-boxes/1), "name" or "spec", "mass_kg"; SI material data -> deck units."""
        if data.get("format", BOXES_FORMAT) != BOXES_FORMAT:
            raise ValueError("geometry format %r, expected %r" % (data.get("format"), BOXES_FORMAT))
        if data.get("units") != "mm":
            raise ValueError("geometry units %r, expected \"mm\"" % data.get("units"))
        if not isinstance(data.get("boxes"), list):
            raise ValueError("geometry has no \"boxes\" list")
        boxes = []
        for b in data["boxes"]:
            mat = (ccx_material_name(b["material"]), b["e_pa"] / 1e6, b["nu"], b["rho_kg_m3"] * 1e-12)
            boxes.append((b["min_mm"], b["max_mm"], mat))
        return cls(boxes, data.get("name") or data.get("spec") or "solid")

    def to_json(self, labels=None):
        """The stage-geometry-boxes/1 document; `labels` maps ccx material names to their labels."""
        labels = labels or {}
        out = []
        for lo, hi, (name, e_mpa, nu, rho) in self.boxes:
            out.append({"min_mm": [round(v, 9) for v in lo], "max_mm": [round(v, 9) for v in hi],
                        "material": labels.get(name, name), "rho_kg_m3": round(rho * 1e12, 9),
                        "e_pa": round(e_mpa * 1e6, 3), "nu": nu})
        return {"format": BOXES_FORMAT, "name": self.name, "units": "mm", "top_z_mm": self.lines[2][-1],
                "mass_kg": round(self.mass_kg(), 12), "boxes": out}

    def classify(self, x, y, z):
        idx = []
        for d, v in enumerate((x, y, z)):
            ln = self.lines[d]
            i = bisect.bisect_right(ln, v) - 1
            if i < 0 or i >= len(ln) - 1:
                return None
            idx.append(i)
        return self._cell_material.get(tuple(idx))

    def mass_kg(self):
        """Sum of box volume x density (the boxes are disjoint)."""
        return sum(box_volume(lo, hi) * m[3] for lo, hi, m in self.boxes) * 1000.0

    def plate_material(self):
        """The material of the largest box face on the top surface: the plate's."""
        top = self.lines[2][-1]
        lo, hi, m = max((b for b in self.boxes if b[1][2] == top),
                        key=lambda b: (b[1][0] - b[0][0]) * (b[1][1] - b[0][1]))
        return m

    def graded_lines(self, axis):
        """The block edges to grade towards (axis 0: x, 1: y): faces of boxes of a material other
        than the plate's, strictly inside the solid's extent, with another material across the face
        centre (faces between two boxes of one block are not edges).  There the thin plate is bonded
        to a stiff block along a re-entrant corner (a bending singularity)."""
        plate = self.plate_material()
        ln = self.lines[axis]
        eps = 1e-6
        out = []
        for lo, hi, m in self.boxes:
            if m == plate:
                continue
            centre = [0.5 * (a + b) for a, b in zip(lo, hi)]
            for c, outward in ((lo[axis], -1.0), (hi[axis], 1.0)):
                if not ln[0] < c < ln[-1]:
                    continue
                p = list(centre)
                p[axis] = c + outward * eps
                if self.classify(*p) != m:
                    out.append(c)
        return dedupe(out)

    def mesh(self, h, hz=None, grade=None):
        """Structured mesh, target size h in plan and hz (default h) vertically.  With blocks of
        another material than the plate and grade > 0, elements are graded (smallest h/grade)
        towards the blocks' edges inside the plate (`graded_lines`), where the thin plate is
        effectively clamped along a re-entrant corner (a bending singularity that otherwise limits
        the convergence of a uniform mesh to about O(h))."""
        hz = h if hz is None else hz
        grade = GRADE if grade is None else grade
        plan = []
        for axis in (0, 1):
            graded = self.graded_lines(axis) if grade else ()
            plan.append(subdivide(self.lines[axis], h, graded, h / grade if graded else None))
        return Mesh(plan[0], plan[1], subdivide(self.lines[2], hz), self.classify)


# ----------------------------------------------------------------------------------------------
# the stage
# ----------------------------------------------------------------------------------------------
class Stage:
    def __init__(self, theta_p, magnets, L=L, al=AL6061, mag=NDFEB):
        self.t_b, self.w_e, self.s, self.w_i, self.h_r = [float(v) for v in theta_p]
        self.magnets = bool(magnets)
        self.L = L
        self.al, self.mag = al, mag
        h = L / 2
        assert self.t_b > 0 and self.h_r >= 0
        if self.h_r > 0:
            assert 0 < self.w_e and 0 < self.w_i
            assert self.w_i / 2 < self.s - self.w_i / 2 and self.s + self.w_i / 2 < h - self.w_e, \
                "inner ribs must not touch each other or the perimeter rib"

    def in_rib_plan(self, x, y):
        h = self.L / 2
        if abs(x) > h - self.w_e or abs(y) > h - self.w_e:
            return True
        for c in (0.0, self.s, -self.s):
            if abs(x - c) < self.w_i / 2 or abs(y - c) < self.w_i / 2:
                return True
        return False

    def classify(self, x, y, z):
        if z > -self.t_b:
            return self.al
        if self.magnets and z > -self.t_b - MAG_T and abs(x) > self.L / 2 - MAG_SIZE and abs(y) > self.L / 2 - MAG_SIZE:
            return self.mag
        if self.h_r > 0 and z > -self.t_b - self.h_r and self.in_rib_plan(x, y):
            return self.al
        return None

    def plan_lines(self):
        h = self.L / 2
        v = [-h, h]
        if self.h_r > 0:
            v += [-(h - self.w_e), h - self.w_e]
            for c in (0.0, self.s, -self.s):
                v += [c - self.w_i / 2, c + self.w_i / 2]
        if self.magnets:
            v += [-(h - MAG_SIZE), h - MAG_SIZE]
        return dedupe(v)

    def z_lines(self):
        v = [0.0, -self.t_b]
        if self.h_r > 0:
            v.append(-self.t_b - self.h_r)
        if self.magnets:
            v.append(-self.t_b - MAG_T)
        return dedupe(v)

    def boxes(self):
        """The solid as disjoint boxes (the stage-geometry-boxes/1 list): the cells of the grid of
        every face, classified by `classify` and merged."""
        pl = self.plan_lines()
        return merge_cells(pl, pl, self.z_lines(), self.classify)

    def solid(self):
        return BoxSolid(self.boxes())

    def mesh(self, h, hz=None, grade=None):
        """Structured mesh of `boxes()`, target size h in plan and hz (default h) vertically; with
        magnets, graded towards their inner edges (BoxSolid.mesh)."""
        return self.solid().mesh(h, hz, grade)

    def closed_form_mass_kg(self):
        """Exact solid mass: plate + rib union (crossings once) + magnets, magnets replacing the rib
        volume they overlap."""
        L, t_b, w_e, s, w_i, h_r = self.L, self.t_b, self.w_e, self.s, self.w_i, self.h_r
        rho_al, rho_m = self.al[3], self.mag[3]
        inner = L - 2 * w_e
        rib_area = (L * L - inner * inner) + 6 * w_i * inner - 9 * w_i * w_i if h_r > 0 else 0.0
        v_al = L * L * t_b + rib_area * h_r
        m = 0.0
        if self.magnets:
            # rib plan area inside one 60x60 footprint [90,150]^2: strips in x cover a length `a` of
            # [90,150], strips in y the same `a`; union area = 60 a + 60 a - a^2
            lo, hi = L / 2 - MAG_SIZE, L / 2
            ivs = [(L / 2 - w_e, L / 2), (s - w_i / 2, s + w_i / 2)]
            a = measure_union([(max(lo, p), min(hi, q)) for p, q in ivs if min(hi, q) > max(lo, p)])
            fp_rib = 2 * MAG_SIZE * a - a * a if h_r > 0 else 0.0
            v_al -= 4 * fp_rib * min(MAG_T, h_r)
            m += 4 * MAG_SIZE * MAG_SIZE * MAG_T * rho_m
        return (m + v_al * rho_al) * 1000.0


# ----------------------------------------------------------------------------------------------
# a general stage (issue 28): rectangular plate, straight ribs anywhere, blocks anywhere
# ----------------------------------------------------------------------------------------------
class Layout:
    """Plate lx x ly x t_plate centred on the origin, top face z = 0; straight ribs under it, each
    {"axis": "x" or "y" (the direction it runs), "centre": mm across, "width", "height", optional
    "extent": (from, to) mm along it, default edge to edge}; blocks under it, each {"centre": (x, y),
    "size": (sx, sy, sz), "material"}.  Where members overlap: plate, then blocks, then ribs (a block
    replaces the rib volume it overlaps, a rib deeper than the block continues below it), crossings
    once.  `solid()` gives the disjoint boxes; `closed_form_mass_kg` is inclusion-exclusion over the
    members, independent of the grid."""

    def __init__(self, name, lx, ly, t_plate, ribs=(), blocks=(), material=AL6061):
        self.name, self.lx, self.ly, self.t_plate = name, float(lx), float(ly), float(t_plate)
        self.ribs, self.blocks, self.material = list(ribs), list(blocks), material
        if min(self.lx, self.ly, self.t_plate) <= 0:
            raise ValueError("%s: plate %s x %s x %s mm" % (name, lx, ly, t_plate))
        self._members = self._build_members()

    def describe(self):
        """Plain data of the layout (stored next to its boxes in reference.json)."""
        return {"plate_mm": [self.lx, self.ly, self.t_plate], "plate_material": self.material[0],
                "ribs": [dict(r, extent=list(r.get("extent") or self._full(r))) for r in self.ribs],
                "blocks": [{"centre_mm": list(b["centre"]), "size_mm": list(b["size"]),
                            "material": b["material"][0]} for b in self.blocks]}

    def _full(self, rib):
        half = (self.lx if rib["axis"] == "x" else self.ly) / 2
        return (-half, half)

    def members(self):
        """[(lo, hi, material)] in priority order: plate, blocks, ribs."""
        return self._members

    def _build_members(self):
        t = self.t_plate
        out = [((-self.lx / 2, -self.ly / 2, -t), (self.lx / 2, self.ly / 2, 0.0), self.material)]
        for b in self.blocks:
            (cx, cy), (sx, sy, sz) = b["centre"], b["size"]
            out.append(((cx - sx / 2, cy - sy / 2, -t - sz), (cx + sx / 2, cy + sy / 2, -t), b["material"]))
        for r in self.ribs:
            a, b = r.get("extent") or self._full(r)
            c, w, h = r["centre"], r["width"], r["height"]
            if r["axis"] == "x":
                lo, hi = (a, c - w / 2, -t - h), (b, c + w / 2, -t)
            elif r["axis"] == "y":
                lo, hi = (c - w / 2, a, -t - h), (c + w / 2, b, -t)
            else:
                raise ValueError("%s: rib axis %r, expected x or y" % (self.name, r["axis"]))
            out.append((lo, hi, self.material))
        for lo, hi, _ in out:
            if not (all(h > l for l, h in zip(lo, hi)) and -self.lx / 2 <= lo[0] and hi[0] <= self.lx / 2
                    and -self.ly / 2 <= lo[1] and hi[1] <= self.ly / 2):
                raise ValueError("%s: member %s..%s empty or outside the plate" % (self.name, lo, hi))
        return out

    def classify(self, x, y, z):
        for lo, hi, m in self.members():
            if all(l < v < h for l, v, h in zip(lo, (x, y, z), hi)):
                return m
        return None

    def solid(self):
        ms = self.members()
        lines = [dedupe([m[0][d] for m in ms] + [m[1][d] for m in ms]) for d in range(3)]
        return BoxSolid(merge_cells(lines[0], lines[1], lines[2], self.classify), self.name)

    def closed_form_mass_kg(self):
        """Each member's volume minus its overlap with the members before it (inclusion-exclusion)."""
        ms = self.members()
        total = 0.0
        for n, (lo, hi, m) in enumerate(ms):
            over = [box_intersection((lo, hi), p[:2]) for p in ms[:n]]
            v = box_volume(lo, hi) - union_volume([b for b in over if b is not None])
            total += v * m[3]
        return total * 1000.0


def measure_union(ivs):
    tot, end = 0.0, -math.inf
    for p, q in sorted(ivs):
        if q <= end:
            continue
        tot += q - max(p, end)
        end = q
    return tot


# ----------------------------------------------------------------------------------------------
# running ccx and reading the eigenvalues
# ----------------------------------------------------------------------------------------------
def ccx_version():
    try:
        out = subprocess.run(["ccx", "-v"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    m = re.search(r"Version\s+(\S+)", out)
    return m.group(1) if m else out.strip()


def parse_eigenvalues(dat_text):
    """Eigenvalues (rad/s)^2 from the first 'E I G E N V A L U E   O U T P U T' block of a .dat file."""
    i = dat_text.find("E I G E N V A L U E   O U T P U T")
    if i < 0:
        raise RuntimeError("no eigenvalue output in .dat")
    lam = []
    started = False
    for line in dat_text[i:].splitlines()[1:]:
        toks = line.split()
        if len(toks) >= 3 and toks[0].isdigit():
            try:
                lam.append(float(toks[1]))
            except ValueError:
                raise RuntimeError("cannot parse eigenvalue line: %r" % line)
            started = True
        elif started and toks:
            break
    return lam


def parse_total_effective_mass(dat_text):
    """The six totals of 'T O T A L   E F F E C T I V E   M A S S' (x, y, z translation in mass units,
    then rotations).  With the six rigid modes among the computed ones, the translational totals are
    ccx's own total mass of the model."""
    i = dat_text.find("T O T A L   E F F E C T I V E   M A S S")
    if i < 0:
        return None
    for line in dat_text[i:].splitlines()[1:]:
        toks = line.split()
        if len(toks) == 6:
            try:
                return [float(t) for t in toks]
            except ValueError:
                continue
    return None


def eig_to_hz(lam):
    return [math.copysign(math.sqrt(abs(v)), v) / (2 * math.pi) for v in lam]


def run_ccx(mesh, n_modes, workdir=None, keep=False, job="stage", timeout=3600):
    """Write the deck, run ccx single-threaded (nice 5); return (hz list, seconds, ccx mass in kg)."""
    if shutil.which("ccx") is None:
        raise RuntimeError("ccx not found (Debian package calculix-ccx)")
    own = workdir is None
    wd = tempfile.mkdtemp(prefix="ccxref-") if own else workdir
    os.makedirs(wd, exist_ok=True)
    mesh.write_inp(os.path.join(wd, job + ".inp"), n_modes, title=job)
    env = dict(os.environ, OMP_NUM_THREADS="1", CCX_NPROC_STIFFNESS="1",
               CCX_NPROC_EQUATION_SOLVER="1", CCX_NPROC_RESULTS="1")
    t0 = time.time()
    p = subprocess.run(["nice", "-n", "5", "ccx", "-i", job], cwd=wd, env=env,
                       capture_output=True, text=True, timeout=timeout)
    secs = time.time() - t0
    dat = os.path.join(wd, job + ".dat")
    if p.returncode != 0 or not os.path.exists(dat):
        raise RuntimeError("ccx failed (rc %d) in %s:\n%s" % (p.returncode, wd, p.stdout[-3000:]))
    if "*ERROR" in p.stdout:
        raise RuntimeError("ccx reported an error in %s:\n%s" % (wd, p.stdout[-3000:]))
    with open(dat) as f:
        text = f.read()
    lam = parse_eigenvalues(text)
    tem = parse_total_effective_mass(text)
    mass_ccx = None if tem is None else [v * 1000.0 for v in tem[:3]]
    if len(lam) != n_modes:
        raise RuntimeError("asked %d eigenvalues, .dat has %d" % (n_modes, len(lam)))
    if own and not keep:
        shutil.rmtree(wd, ignore_errors=True)
    return eig_to_hz(lam), secs, mass_ccx


def split_rigid(hz, n_rigid=6):
    """(rigid list, flexible list); raises unless exactly n_rigid modes are below RIGID_HZ_MAX."""
    rigid = [f for f in hz if abs(f) < RIGID_HZ_MAX]
    flex = [f for f in hz if abs(f) >= RIGID_HZ_MAX]
    if len(rigid) != n_rigid or hz[:n_rigid] != rigid:
        raise RuntimeError("expected %d rigid modes below %g Hz, got %s" % (n_rigid, RIGID_HZ_MAX, hz[:8]))
    return rigid, flex
