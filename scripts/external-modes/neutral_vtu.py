#!/usr/bin/env python3
"""Adds the frequencies and modal masses to a .vtu, making it a modal model in the neutral format.

meshio writes points, cells and point data (one 3-component array per mode) but no VTK FieldData, which
holds the frequencies and modal masses of the neutral format. This script adds them:

    python3 scripts/external-modes/neutral_vtu.py modes.vtu --frequencies-hz 92.4,454.7,593.7 [--modal-masses 1,1,1]

The point-data arrays must be named mode_1, mode_2, ... (in the order of the frequencies); the modal
masses (phi^T M phi of the arrays as stored, default 1: mass-normalized) are in the file's units.
Python 3 standard library only; the file is rewritten atomically (ASCII arrays as meshio's binary=False
writes them).
"""
import argparse
import os
import sys
import tempfile
import xml.etree.ElementTree as ET


def numbers(text, what):
    try:
        values = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        sys.exit("%s: %r is not a comma-separated list of numbers" % (what, text))
    if not values:
        sys.exit("%s: no values" % what)
    return values


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("vtu")
    ap.add_argument("--frequencies-hz", required=True)
    ap.add_argument("--modal-masses", default=None)
    args = ap.parse_args()
    freqs = numbers(args.frequencies_hz, "--frequencies-hz")
    masses = numbers(args.modal_masses, "--modal-masses") if args.modal_masses else [1.0] * len(freqs)
    if len(masses) != len(freqs):
        sys.exit("%d modal masses for %d frequencies" % (len(masses), len(freqs)))
    tree = ET.parse(args.vtu)
    grid = tree.getroot().find("UnstructuredGrid")
    if grid is None:
        sys.exit("%s: not a VTK UnstructuredGrid file" % args.vtu)
    names = {da.get("Name") for da in grid.iter("DataArray")}
    missing = [k for k in range(1, len(freqs) + 1) if "mode_%d" % k not in names]
    if missing:
        sys.exit("%s: no point data mode_%d for frequency %d" % (args.vtu, missing[0], missing[0]))
    for old in grid.findall("FieldData"):
        grid.remove(old)
    fd = ET.Element("FieldData")
    for name, values in (("frequency_hz", freqs), ("modal_mass", masses)):
        da = ET.SubElement(fd, "DataArray", type="Float64", Name=name,
                           NumberOfTuples=str(len(values)), format="ascii")
        da.text = " ".join(repr(v) for v in values)
    grid.insert(0, fd)
    directory = os.path.dirname(os.path.abspath(args.vtu))
    fd_out, tmp = tempfile.mkstemp(dir=directory, suffix=".vtu.tmp")
    os.close(fd_out)
    try:
        tree.write(tmp, xml_declaration=True, encoding="utf-8")
        os.replace(tmp, args.vtu)
    except BaseException:
        os.unlink(tmp)
        raise
    print("%s: %d modes" % (args.vtu, len(freqs)))


if __name__ == "__main__":
    main()
