#!/usr/bin/env python3
"""Prints the rows of the README's accuracy tables from `rcv-est eval --json`.

Usage: python3 docs/accuracy_tables.py [path/to/rcv-est]   (default: target/release/rcv-est)

Runs the commands A-D the README names, then prints each table's rows as
Markdown ("a / b" = mean / worst over the seeds). The RAV4 rows of command A
come from the same run (the `--real` log of `eval`).
"""
import json
import subprocess
import sys

EXE = sys.argv[1] if len(sys.argv) > 1 else "target/release/rcv-est"
CMDS = {
    "A": ["--variants",
          "default,forward,thesis,no-latency,latency-speed,no-gps-bias,no-sensor-bias"],
    "B": ["--no-real", "--variants", "default,no-latency,latency-speed", "--gps-latency", "0.2"],
    "C": ["--no-real", "--variants", "default,no-sensor-bias",
          "--wheel-radius-error", "0.02", "--gyro-bias", "0.005"],
    "D": ["--no-real", "--variants", "default,forward,no-gating", "--gps-outliers", "0.02"],
}
CASES = ["straight-uturn", "slalom", "circle"]


def run(key):
    out = subprocess.run([EXE, "eval", "--json", "-q", *CMDS[key]],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def pick(rows, case, variant):
    return [r for r in rows if r["case"] == case and r["variant"] == variant]


def mw(vals, f="{:.3f}"):
    vals = list(vals)
    return f"{f.format(sum(vals) / len(vals))} / {f.format(max(vals))}"


def mean(vals):
    vals = list(vals)
    return sum(vals) / len(vals)


def main():
    r = {k: run(k) for k in CMDS}
    a = r["A"]
    print("## Smoothing (A)")
    for c in CASES + ["comma2k19-rav4"]:
        s, f = pick(a, c, "default"), pick(a, c, "forward")
        gain = 100 * (1 - mean(x["rms_m"] for x in s) / mean(x["rms_m"] for x in f))
        print(f"| {c} | {mw(x['rms_m'] for x in s)} | {mw(x['rms_m'] for x in f)} | {gain:.1f} % | "
              f"{mean(x['rms_vy'] for x in s):.4f} / {mean(x['rms_vy'] for x in f):.4f} | "
              f"{mean(x['rms_yaw_rate'] for x in s):.5f} / {mean(x['rms_yaw_rate'] for x in f):.5f} |"
              + (f" latency {s[0]['latency_s']:.3f} s" if c == "comma2k19-rav4" else ""))
    print("## Latency (B, then A)")
    for key in ["B", "A"]:
        for c in CASES + (["comma2k19-rav4"] if key == "A" else []):
            d, n = pick(r[key], c, "default"), pick(r[key], c, "no-latency")
            sp = pick(r[key], c, "latency-speed")

            def err(rows):
                if c == "comma2k19-rav4":
                    return "estimate %.3f s" % rows[0]["latency_s"]
                return mw(abs(x["latency_s"] - (x["latency_true_s"] or 0.0)) for x in rows)
            print(f"| {c}, {key} | {mw(x['rms_m'] for x in d)} | {err(d)} | "
                  f"{mw(x['rms_m'] for x in sp)} | {err(sp)} | "
                  f"{mw(x['rms_m'] for x in n)} |")
    print("## Sensor-error states (C, RAV4 from A)")
    for key, cases in [("C", CASES), ("A", ["comma2k19-rav4"])]:
        for c in cases:
            d, n = pick(r[key], c, "default"), pick(r[key], c, "no-sensor-bias")
            if key == "C":
                se = mw((abs(x["wheel_scale"] - x["wheel_scale_true"]) for x in d), "{:.4f}")
                ge = mw((abs(x["gyro_bias_rad_s"] - x["gyro_bias_true_rad_s"]) for x in d), "{:.5f}")
            else:
                se = f"(estimate {d[0]['wheel_scale']:.4f})"
                ge = f"(estimate {d[0]['gyro_bias_rad_s']:.5f})"
            print(f"| {c} | {mw(x['rms_m'] for x in d)} | {mw(x['rms_vx'] for x in d)} | {se} | {ge} | "
                  f"{mw(x['rms_m'] for x in n)} | {mw(x['rms_vx'] for x in n)} |")
    print("## GPS-bias states (A): with / without, mean")
    for c in CASES + ["comma2k19-rav4"]:
        print(f"{c}: {mean(x['rms_m'] for x in pick(a, c, 'default')):.3f} / "
              f"{mean(x['rms_m'] for x in pick(a, c, 'no-gps-bias')):.3f}")
    print("## Gating (D)")
    for c in CASES:
        out = []
        for v in ["default", "forward", "no-gating"]:
            p = pick(r["D"], c, v)
            # outliers_rejected and good_rejected are fractions per log.
            rej = 100 * min(x["outliers_rejected"] for x in p)
            good = max(x["good_rejected"] for x in p) * 100
            shift = max(x["outlier_shift_m"] for x in p)
            out.append((mw(x["rms_m"] for x in p), rej, good, shift))
        (g, gr, gg, gs), (f, fr, fg, fs), (u, _, _, us) = out
        print(f"| {c} | {g} | {gr:.0f} % | ≤ {gg:.2f} % | {gs:.2f} | {fs:.2f} | {u} | {us:.2f} |")
    print("## Thesis (A)")
    for c in CASES + ["comma2k19-rav4"]:
        s, f, t = (pick(a, c, v) for v in ["default", "forward", "thesis"])
        print(f"| {c} | {mw(x['rms_m'] for x in s)} | {mw(x['rms_m'] for x in f)} | "
              f"{mw(x['rms_m'] for x in t)} | {mean(x['rms_vx'] for x in s):.3f} / "
              f"{mean(x['rms_vx'] for x in f):.3f} / {mean(x['rms_vx'] for x in t):.3f} |")


if __name__ == "__main__":
    main()
