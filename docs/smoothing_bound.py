#!/usr/bin/env python3
"""The best position RMS any smoother and any forward filter can reach on the
simulated manoeuvres, and so the largest smoothing gain these logs allow.

An oracle knows the dead reckoning exactly (the true track up to an unknown
constant offset c) and the simulator's GPS error model exactly: per axis a
Gauss-Markov bias (sigma_b^2 = 30 % of sigma^2, tau = 30 s) plus white noise,
sigma = CEP50 / 1.1774 with CEP50 = 2.5 m. The fixes then read
z_i - p_i = c + b_i + w_i, and the best linear unbiased estimate of c from
fixes 1..k is generalised least squares, c_k = (1' S^-1 1)^-1 1' S^-1 e with
S_ij = sigma_b^2 exp(-|t_i - t_j|/tau) + sigma_w^2 delta_ij. The smoother's
error is |c_n| at every epoch; the forward filter's at a reference epoch t is
|c_k| with k the last fix at or before t. Scored at the reference's epochs,
as `rcv-est cep` does.

Usage: docs/smoothing_bound.py [RCV_EST_BINARY]   (simulates seeds 1-5 into
a temporary folder; needs numpy and pandas)
"""
import subprocess, sys, tempfile, os
import numpy as np, pandas as pd

R = 6378137.0
SB = 2.5 / 1.1774 * np.sqrt(0.3)
SW = 2.5 / 1.1774 * np.sqrt(0.7)
TAU = 30.0


def enu(lat, lon, lat0, lon0):
    return (np.radians(lon - lon0) * R * np.cos(np.radians(lat0)),
            np.radians(lat - lat0) * R)


def main():
    exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/rcv-est"
    with tempfile.TemporaryDirectory() as tmp:
        for sc in ["straight-uturn", "slalom", "circle"]:
            sm, fw = [], []
            for seed in range(1, 6):
                d = os.path.join(tmp, f"{sc}-{seed}")
                subprocess.run([exe, "simulate", "--scenario", sc, "--seed", str(seed),
                                "-o", d, "-q"], check=True)
                tr = pd.read_csv(os.path.join(d, "truth.csv"))
                g = pd.read_csv(os.path.join(d, "gps.csv"))
                lat0, lon0 = tr.lat[0], tr.lon[0]
                te, tn = enu(tr.lat.values, tr.lon.values, lat0, lon0)
                ge, gn = enu(g.lat.values, g.lon.values, lat0, lon0)
                t = g.t.values
                e = np.vstack([ge - np.interp(t, tr.t, te), gn - np.interp(t, tr.t, tn)]).T
                s = SB**2 * np.exp(-np.abs(t[:, None] - t[None, :]) / TAU) + SW**2 * np.eye(len(t))
                ck = []
                for k in range(1, len(t) + 1):
                    si = np.linalg.inv(s[:k, :k])
                    one = np.ones(k)
                    ck.append((one @ si @ e[:k]) / (one @ si @ one))
                ck = np.array(ck)
                ref = tr.t.values[(tr.t.values >= t[0]) & (tr.t.values <= t[-1])]
                k = np.searchsorted(t, ref, side="right") - 1
                sm.append(np.hypot(*ck[-1]))
                fw.append(np.sqrt(np.mean(np.sum(ck[k] ** 2, axis=1))))
            a, b = np.mean(sm), np.mean(fw)
            print(f"{sc:15s} oracle smoother {a:.3f} m, oracle forward {b:.3f} m, "
                  f"gain {100 * (1 - a / b):.1f} %")


if __name__ == "__main__":
    main()
