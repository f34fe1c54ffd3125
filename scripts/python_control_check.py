"""Independent check of a design point's coupled sampled loop with python-control (PyPI `control`).

The loop the stage FMU runs: every mode of the design point (rigid modes as double integrators),
discretized by zero-order hold at the design point's sample time; each channel's controller
C_k(s) = kp (s + wi)/s (s/wd + 1) wlp^2/(s^2 + 2 zlp wlp s + wlp^2) discretized by Tustin; the
channels decoupled by T_u, T_y and all closed at once (no computation delay). Prints one JSON object:
the spectral radius of the discrete closed loop and the peak of sigma_max(S(e^{jwT})) on a dense grid.

Usage: python_control_check.py DESIGN-POINT.json
"""

import json
import sys

import control as ct
import numpy as np


def channel_plant(d):
    b, c = np.array(d["b"]), np.array(d["c"])
    t_u, t_y = np.array(d["t_u"]), np.array(d["t_y"])
    n = len(d["modes"])
    a = np.zeros((2 * n, 2 * n))
    bp = np.zeros((2 * n, b.shape[1]))
    cp = np.zeros((c.shape[0], 2 * n))
    for i, m in enumerate(d["modes"]):
        w, z = m["omega_rad_s"], m["zeta"]
        a[2 * i, 2 * i + 1] = 1.0
        a[2 * i + 1, 2 * i] = -w * w
        a[2 * i + 1, 2 * i + 1] = -2.0 * z * w
        bp[2 * i + 1, :] = b[i, :]
        cp[:, 2 * i] = c[:, i]
    return ct.ss(a, bp @ t_u, t_y @ cp, 0)


def controller(p):
    s = ct.tf("s")
    wlp = p["wlp_rad_s"]
    return (p["kp"] * (s + p["wi_rad_s"]) / s * (s / p["wd_rad_s"] + 1)
            * wlp**2 / (s**2 + 2 * p["zlp"] * wlp * s + wlp**2))


def main(path):
    d = json.load(open(path))
    ts = d["sample_time_s"]
    plant = ct.c2d(channel_plant(d), ts, method="zoh")
    k = ct.append(*[ct.c2d(ct.ss(controller(ch["controller"])), ts, method="tustin")
                    for ch in d["channels"]])
    loop = ct.series(k, plant)
    nk = len(d["channels"])
    closed = ct.feedback(loop, np.eye(nk))
    radius = float(max(abs(np.linalg.eigvals(closed.A))))
    identity = ct.ss(np.zeros((0, 0)), np.zeros((0, nk)), np.zeros((nk, 0)), np.eye(nk), ts)
    sens = ct.feedback(identity, loop)
    w = np.concatenate([np.linspace(1.0, 2 * np.pi * 2000, 20000),
                        np.geomspace(2 * np.pi * 2000, 0.999 * np.pi / ts, 4000)])
    resp = np.asarray(sens.frequency_response(w).frdata)
    peak = max(float(np.linalg.svd(resp[:, :, i], compute_uv=False)[0]) for i in range(len(w)))
    print(json.dumps({"spectral_radius": radius, "peak_sigma_max_s": peak}))


if __name__ == "__main__":
    main(sys.argv[1])
