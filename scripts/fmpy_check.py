#!/usr/bin/env python3
"""External check of a stage FMU with fmpy (PyPI), the reference FMI importer.

    fmpy_check.py simulate FMU --stop-time T --step H [--input IN.csv] [--param NAME=VALUE]... --output OUT.csv

runs fmpy's Co-Simulation master with communication step H (fmpy's `output_interval`) and writes
`time,<every output>` in model-description order, floats in repr (round-trip) form, so the Rust
importer's `optimizer simulate` output can be compared number by number.

Input semantics: fmpy interpolates Real inputs linearly between rows and, at a repeated time
(an event), applies the row after the event from that time on. A table whose values only change
at repeated times is therefore piecewise constant in both importers; the callers write such tables.
fmpy evaluates a held value as w0 v0 + w1 v1, which may differ from v by one ulp, so the two runs agree
to about 1e-10 relative, not bit for bit.

`--param NAME=VALUE` sets a start value before initialization (fmpy's `start_values`): true/false
for a Boolean, a whole number for an Integer, else a float, chosen by the variable's type. Outputs
of type Integer and Boolean are written as floats (a Boolean as 1.0/0.0), as `optimizer simulate`
writes them.

`fmpy validate FMU` (the other external check) is run as `python -m fmpy validate FMU`.
"""
import argparse
import csv
import sys

import numpy as np
from fmpy import read_model_description, simulate_fmu


def read_input(path):
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f) if r]
    header, data = rows[0], rows[1:]
    dtype = [(name.strip(), np.float64) for name in header]
    return np.array([tuple(float(v) for v in r) for r in data], dtype=dtype)


def start_values(md, params):
    types = {v.name: v.type for v in md.modelVariables}
    values = {}
    for text in params:
        name, value = text.split("=", 1)
        kind = types[name]
        if kind == "Boolean":
            values[name] = {"true": True, "1": True, "false": False, "0": False}[value]
        elif kind in ("Integer", "Enumeration"):
            values[name] = int(value)
        else:
            values[name] = float(value)
    return values


def simulate(args):
    md = read_model_description(args.fmu)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    signals = read_input(args.input) if args.input else None
    result = simulate_fmu(
        args.fmu,
        fmi_type="CoSimulation",
        start_time=0.0,
        stop_time=args.stop_time,
        output_interval=args.step,
        input=signals,
        output=outputs,
        start_values=start_values(md, args.param),
    )
    with open(args.output, "w", newline="") as f:
        f.write(",".join(["time"] + outputs) + "\n")
        for row in result:
            f.write(",".join(repr(float(row[name])) for name in ["time"] + outputs) + "\n")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate")
    sim.add_argument("fmu")
    sim.add_argument("--stop-time", type=float, required=True)
    sim.add_argument("--step", type=float, required=True)
    sim.add_argument("--input")
    sim.add_argument("--param", action="append", default=[])
    sim.add_argument("--output", required=True)
    args = parser.parse_args()
    if args.command == "simulate":
        simulate(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
