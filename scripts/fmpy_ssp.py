#!/usr/bin/env python3
"""External check of an SSP system with fmpy's SSP simulation (fmpy.ssp.simulation.simulate_ssp).

    fmpy_ssp.py SYSTEM.ssp --stop-time T --step H --output OUT.csv

runs fmpy's master (fixed step H, Jacobi: every component steps with the inputs of the previous
exchange, then all connections are applied; every connector starts at 0, so there is no exchange
before the first step) and writes `time,<every connected output>` (SSD connection order,
`<component>.<connector>`, floats in repr form) for comparison with
`optimizer cosim --scheme jacobi --no-initial-exchange`.

What this script adds around simulate_ssp, and why:
- simulate_ssp applies parameters only from its `parameter_set` argument, not from the SSD's
  ParameterBindings: the SSD's inline parameter set is read with fmpy's own reader and passed in;
  Boolean values are converted from their literals ("false") to 0/1 first, because fmpy sets a
  Boolean as `value != 0.0`, which is True for the string "false".
- fmpy labels each result row with the time at the start of the step whose results it holds: the
  rows are relabelled with the time at the end of that step (t + H), the time the values belong to.
  fmpy accumulates `time += H`; the relabelled times are k H like ours, and only the first
  round(T / H) rows are kept (the accumulated time may allow one extra step).
"""
import argparse
import sys

from fmpy.ssp.ssd import read_ssd
from fmpy.ssp.simulation import simulate_ssp


def parameter_set(ssd):
    sets = [s for b in ssd.system.parameterBindings for s in b.parameterValues]
    if not sets:
        return None
    merged = sets[0]
    for extra in sets[1:]:
        merged.parameters += extra.parameters
    for p in merged.parameters:
        if p.type == "Boolean":
            p.value = {"true": 1.0, "1": 1.0, "false": 0.0, "0": 0.0}[p.value]
    return merged


def signals(ssd):
    names = []
    for c in ssd.system.connections:
        name = c.startElement + "." + c.startConnector
        if name not in names:
            names.append(name)
    return names


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("ssp")
    parser.add_argument("--stop-time", type=float, required=True)
    parser.add_argument("--step", type=float, required=True)
    parser.add_argument("--output", required=True)
    args = parser.parse_args()
    ssd = read_ssd(args.ssp)
    names = signals(ssd)
    result = simulate_ssp(args.ssp, stop_time=args.stop_time, step_size=args.step,
                          parameter_set=parameter_set(ssd))
    n_steps = int(round(args.stop_time / args.step))
    with open(args.output, "w", newline="") as f:
        f.write(",".join(["time"] + names) + "\n")
        for k, row in enumerate(result[:n_steps]):
            values = [repr((k + 1) * args.step)] + [repr(float(row[name])) for name in names]
            f.write(",".join(values) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
