#!/usr/bin/env python3
"""bench/filterpy_pipeline.py: rcv-est's forward pipeline written with FilterPy.

Why: the speed reference of issues 7 and 16 ("the default run at least 150x
faster than the FilterPy pipeline on the same 10-minute log"). It reads the
same CSV log directory (SPEC section 2), runs the same filters with the same
parameters as `rcv-est fuse --no-smooth --gps-latency 0`, writes an
estimates CSV, and prints IMU steps per second. docs/performance.md lists
what it does and does not replicate; in short:

- replicated: pre-processing (the IMU carried to the CoG and turned into the
  body axes by the vehicle's [mounting], bank correction from road.csv, wheel
  angular speed x tyre radius, road-wheel angles less the steering offset
  and clamped to the steering limit, GPS to ENU with the exact WGS-84
  transforms, NMEA course to ENU yaw, the initial heading: the first course
  at speed, else the heading scan of the fixes' displacement with its sigma);
  the speed-scale plan (with a GPS speed the UKF estimates the wheel scale;
  without, it is held and the nav KF's ds takes the wheel scale's prior) and
  the heading prior widened to the scan's sigma; the 7-state dynamics UKF
  x = [vx, vy, r, psi, b_g, b_ay, k_w] with MerweScaledSigmaPoints(alpha=
  0.001, beta=2, kappa=0), the double-track linear-tyre model blended with
  the kinematic model at low speed, Heun sub-steps, the measurement models
  (gyro, lateral accelerometer, four wheel hub speeds / k_w or, for four
  equal speeds, the rear pair's mean, GPS course and speed at the antenna
  with NIS gates; a fix without a speed has its course judged by the
  filter's speed); the multi-rate event loop as
  src/estimator/dynamics/event_loop.rs runs it (predict to each IMU
  sample's and fix's stamp; a steering change inside an interval enters its
  prediction as the time average of the held angles; a wheel sample is an
  update at the nearer of the last and next prediction stamps within
  HOLD_MAX_S, else at its own stamp; sigma points redrawn for every update
  as rcv-est does); a log without steering runs the kinematic branch with
  the tyre model off and leaves the side slip empty; the 7-state
  navigation KF of src/estimator/nav.rs, x = [e, n, b_e, b_n, dpsi, ds, dr]:
  position, Gauss-Markov GPS bias, the dynamics heading error dpsi
  (Gauss-Markov, tau 5 s, stationary sd the UKF's own sd_psi, while GPS
  courses anchor the heading; else a random walk driven by the yaw-rate
  error dr), the speed-scale error ds (a random walk); the prediction an
  extended KF step p <- p + (1 + ds) R(psi + dpsi + dr dt/2) v dt
  linearised at the current estimate; the fixes moved from the antenna to
  the CoG; R = max(sd^2 - sd_b^2, 0.04 sd^2) with sd = hacc x
  gps.hacc_scale (the fix's white error only), NIS gate, re-acquisition
  after consecutive rejections, the same predict/update order (to each fix,
  then to each dynamics state); the output heading psi + dpsi, yaw rate
  r + dr and, when the scale comes from the positions, velocities
  (1 + ds) v; the position covariance rotated into the Local frame with its
  east-north term;
- not replicated: the GPS latency estimation (run rcv-est with
  --gps-latency 0 to compare), the self-repair of a run that disagrees with
  its fixes (gps.auto_repair; rcv-est's streamed forward pass, --no-smooth,
  has none either; --compare says if its summary reports one), the log
  checks (IMU clock jumps undone), the RTS smoothers,
  covariance repair by eigenvalue clamping (here: symmetrisation only),
  --method thesis, innovations.csv, summary.json, sensor_errors.csv and the
  lat/lon columns of the output.

Parameters come from `rcv-est fuse --print-config` (TOML) and the vehicle
TOML (vehicles/rcv.toml by default), so both programs run the same numbers.

Usage: filterpy_pipeline.py LOG_DIR [-o estimates.csv] [--config FILE]
       [--vehicle FILE] [--rcv-est BIN] [--json] [--compare]
Needs: pip install filterpy numpy
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time
import tomllib

import numpy as np
from filterpy.kalman import KalmanFilter, MerweScaledSigmaPoints, UnscentedKalmanFilter

G = 9.80665
V_MIN = 0.1
FROZEN_VAR = 1e-12
HOLD_MAX_S = 0.02  # src/estimator/dynamics/mod.rs
HEADING_ERROR_TAU_S = 5.0  # correlation time of the nav KF's dpsi, s (src/estimator/nav.rs)
NAV_SCALE_SD_WITH_SPEED = 0.006  # prior sd of ds with a GPS speed (src/estimator/mod.rs)
HEADING0_SD_MAX_RAD = 1.0  # src/estimator/mod.rs
YAW_ACC_HALF_WINDOW_S = 0.1  # src/estimator/mounting.rs
# The heading scan (src/estimator/preprocess.rs).
HEADING_DISPLACEMENT_MIN_M = 5.0
HEADING_DISPLACEMENT_MIN_HACC = 2.0
STANDSTILL_SPEED_M_S = 0.5
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def wrap_pi(a):
    """Angle wrapped to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def read_csv(path):
    """A CSV stream as a dict of column -> numpy array (None if the file is
    absent); an empty cell (an optional field left out) is NaN."""
    if not os.path.exists(path):
        return None
    with open(path) as f:
        header = f.readline().strip().split(",")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError:
        data = np.atleast_2d(np.genfromtxt(path, delimiter=",", skip_header=1))
    return {h: data[:, i] for i, h in enumerate(header)}


def column(d, k):
    """Column k of a stream as a list of float or None (absent or empty cell)."""
    if d is None or k not in d:
        return None
    return [None if math.isnan(v) else float(v) for v in d[k]]


# --- WGS-84 (eq. 2.5-2.11) ---------------------------------------------------
A_WGS = 6378137.0
F_WGS = 1.0 / 298.257223563
E2 = F_WGS * (2.0 - F_WGS)


def geodetic_to_ecef(lat, lon, h):
    la, lo = np.radians(lat), np.radians(lon)
    n = A_WGS / np.sqrt(1.0 - E2 * np.sin(la) ** 2)
    return np.stack(
        [
            (n + h) * np.cos(la) * np.cos(lo),
            (n + h) * np.cos(la) * np.sin(lo),
            (n * (1.0 - E2) + h) * np.sin(la),
        ]
    )


def to_enu(lat, lon, lat0, lon0, h0):
    p = geodetic_to_ecef(lat, lon, np.full_like(lat, h0))
    p0 = geodetic_to_ecef(np.array([lat0]), np.array([lon0]), np.array([h0]))
    d = p - p0
    la, lo = math.radians(lat0), math.radians(lon0)
    e = -math.sin(lo) * d[0] + math.cos(lo) * d[1]
    n = -math.sin(la) * math.cos(lo) * d[0] - math.sin(la) * math.sin(lo) * d[1] + math.cos(la) * d[2]
    return e, n


# --- Mounting (src/mounting.rs, src/estimator/mounting.rs) ---------------------
def rotation_deg(rpy):
    """Rz(yaw) Ry(pitch) Rx(roll): IMU axes -> body axes."""
    r, p, y = (math.radians(a) for a in rpy)
    sr, cr, sp, cp, sy, cy = math.sin(r), math.cos(r), math.sin(p), math.cos(p), math.sin(y), math.cos(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def regression_slope(t, v, half):
    """Least-squares slope of v against t over the samples within +-half s of each."""
    out = np.zeros(len(t))
    lo = hi = 0
    for i in range(len(t)):
        while t[lo] < t[i] - half:
            lo += 1
        while hi < len(t) and t[hi] <= t[i] + half:
            hi += 1
        tw, vw = t[lo:hi], v[lo:hi]
        tm, vm = tw.sum() / len(tw), vw.sum() / len(vw)
        sxx = ((tw - tm) ** 2).sum()
        out[i] = ((tw - tm) * (vw - vm)).sum() / sxx if sxx > 0.0 else 0.0
    return out


def imu_at_cog(imu, m):
    """(lateral specific force at the CoG in body axes, yaw rate) per IMU sample."""
    pos = m.get("imu_position_m", [0.0] * 3)
    rpy = m.get("imu_rotation_deg", [0.0] * 3)
    if list(pos) == [0.0] * 3 and list(rpy) == [0.0] * 3:
        return imu["ay"], imu["gz"]
    n = len(imu["t"])

    def col(k, default):
        return imu[k] if k in imu else np.full(n, default)

    rot = rotation_deg(rpy)
    f = rot @ np.stack([col("ax", 0.0), imu["ay"], col("az", G)])
    w = rot @ np.stack([col("gx", 0.0), col("gy", 0.0), imu["gz"]])
    r = w[2]
    rd = regression_slope(imu["t"], r, YAW_ACC_HALF_WINDOW_S)
    # y of w_dot x p + w x (w x p) with w = (0, 0, r), w_dot = (0, 0, rd).
    lever_y = rd * pos[0] - r * r * pos[1]
    return f[1] - lever_y, r


# --- The initial heading (src/estimator/preprocess.rs) -------------------------
class HeadingScan:
    """The heading from the fixes' displacement, fed one fix at a time."""

    def __init__(self):
        self.still, self.first_hacc, self.origin, self.scatter, self.started = [], None, None, None, False

    def push(self, e, n, speed, hacc):
        if not self.started:
            self.started, self.first_hacc = True, hacc
        stands = speed is not None and abs(speed) < STANDSTILL_SPEED_M_S
        if self.origin is None:
            if stands:
                self.still.append((e, n))
                return None
            self.origin = self.fix_origin(e, n, hacc)
        if stands:
            return None
        e0, n0, sd0 = self.origin
        sd = max_opt(hacc, self.scatter)
        pair = math.hypot(sd0, sd) if sd0 is not None and sd is not None else None
        d = math.hypot(e - e0, n - n0)
        if d > max(HEADING_DISPLACEMENT_MIN_M, HEADING_DISPLACEMENT_MIN_HACC * (pair or 0.0)):
            return wrap_pi(math.atan2(n - n0, e - e0)), (pair / d if pair is not None else None)
        return None

    def fix_origin(self, e, n, hacc):
        k = len(self.still)
        if k == 0:
            return e, n, hacc
        e0 = sum(p[0] for p in self.still) / k
        n0 = sum(p[1] for p in self.still) / k
        if k >= 2:
            ss = sum((p[0] - e0) ** 2 + (p[1] - n0) ** 2 for p in self.still)
            self.scatter = math.sqrt(ss / (2.0 * (k - 1.0)))
        return e0, n0, max_opt(self.first_hacc, self.scatter)


def max_opt(a, b):
    if a is not None and b is not None:
        return max(a, b)
    return a if a is not None else b


def initial_heading(ge, gn, course, speed, hacc, min_speed):
    """(heading rad ENU, its sd per unit of hacc or None), or None."""
    for c, s in zip(course, speed):
        if s is not None and s >= min_speed and c is not None:
            return c, None
    scan = HeadingScan()
    for i in range(len(ge)):
        h = scan.push(ge[i], gn[i], speed[i], hacc[i])
        if h is not None:
            return h
    return None
# --- The vehicle model (src/estimator/vehicle_model.rs, src/model/) ------------
class VehicleModel:
    def __init__(self, v, dyn):
        self.m = v["mass_kg"]
        self.jz = v["yaw_inertia_kg_m2"]
        self.lf = v["cog_to_front_m"]
        self.lr = v["wheelbase_m"] - self.lf
        self.L = v["wheelbase_m"]
        wf, wr = 0.5 * v["track_front_m"], 0.5 * v["track_rear_m"]
        self.pos = [(self.lf, wf), (self.lf, -wf), (-self.lr, wr), (-self.lr, -wr)]
        cf, cr = v["cornering_stiffness_front_n_per_rad"], v["cornering_stiffness_rear_n_per_rad"]
        self.c = [cf, cf, cr, cr]
        self.vk, self.vd = dyn["v_kinematic_m_s"], dyn["v_dynamic_m_s"]
        self.tau_k = dyn["kinematic_tau_s"]
        self.sub = dyn["substep_fraction"]
        if dyn["model"] != "double-track" or dyn["tyre"] != "linear":
            sys.exit("filterpy_pipeline.py: only the double-track linear-tyre model is written")
        csum = sum(self.c)
        cx2 = sum(c * (x * x + y * y) for c, (x, y) in zip(self.c, self.pos))
        self.csum, self.cx2 = csum, cx2

    def derivatives(self, vx, vy, r, d):
        l = min(max((abs(vx) - self.vk) / (self.vd - self.vk), 0.0), 1.0)
        dvy = dr = ay = 0.0
        if l > 0.0:
            fy_b = mz = 0.0
            for i in range(4):
                xi, yi = self.pos[i]
                vxi, vyi = vx - r * yi, vy + r * xi
                s, c = math.sin(d[i]), math.cos(d[i])
                vlong = c * vxi + s * vyi
                vlat = -s * vxi + c * vyi
                alpha = -math.atan(vlat / max(abs(vlong), V_MIN))
                fy = self.c[i] * alpha
                fxb, fyb = -fy * s, fy * c
                fy_b += fyb
                mz += xi * fyb - yi * fxb
            a_y = fy_b / self.m
            dvy += l * (a_y - r * vx)
            dr += l * mz / self.jz
            ay += l * a_y
        if l < 1.0:
            tf = math.tan(0.5 * (d[0] + d[1]))
            tr = math.tan(0.5 * (d[2] + d[3]))
            vyk = vx * (self.lf * tr + self.lr * tf) / self.L
            rk = vx * (tf - tr) / self.L
            dvyk = (vyk - vy) / self.tau_k
            dvy += (1.0 - l) * dvyk
            dr += (1.0 - l) * (rk - r) / self.tau_k
            ay += (1.0 - l) * (dvyk + r * vx)
        return dvy, dr, ay

    def integrate(self, vx, vy, r, psi, d, dt):
        if dt <= 0.0:
            return vy, r, psi
        v = max(abs(vx), V_MIN)
        tau = min(self.m * v / self.csum, self.jz * v / self.cx2, self.tau_k)
        hmax = max(self.sub * tau, 1e-5)
        n = min(max(math.ceil(dt / hmax), 1), 10000)
        h = dt / n
        for _ in range(n):
            a1, b1, _ = self.derivatives(vx, vy, r, d)
            vy1, r1 = vy + h * a1, r + h * b1
            a2, b2, _ = self.derivatives(vx, vy1, r1, d)
            psi += 0.5 * h * (r + r1)
            vy += 0.5 * h * (a1 + a2)
            r += 0.5 * h * (b1 + b2)
        return vy, r, psi

    def hub_speeds(self, vx, vy, r, d):
        out = np.empty(4)
        for i in range(4):
            xi, yi = self.pos[i]
            out[i] = math.cos(d[i]) * (vx - r * yi) + math.sin(d[i]) * (vy + r * xi)
        return out


def without_tyre_model(cfg):
    """A log without steering (src/estimator/no_steering.rs): the kinematic
    branch at every speed, vy held at 0, r a random walk, no a_y."""
    cfg["dynamics"]["v_kinematic_m_s"] = 1e300
    cfg["dynamics"]["v_dynamic_m_s"] = 2e300
    cfg["dynamics"]["kinematic_tau_s"] = 1e9
    cfg["process"]["vy"] = 1e-6
    cfg["initial"]["vy"] = 1e-6
    cfg["process"]["yaw_rate"] = max(cfg["process"]["yaw_rate"], 2.0)
    cfg["measurement"]["ay_m_s2"] = 1e3
    cfg["states"]["ay_bias"] = False


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("log")
    ap.add_argument("-o", "--output", default=None)
    ap.add_argument("--config", default=None, help="rcv-est config TOML (default: rcv-est's defaults)")
    ap.add_argument("--vehicle", default=None, help="vehicle TOML (default: vehicles/rcv.toml, rcv-est's default)")
    ap.add_argument("--rcv-est", default=os.path.join(ROOT, "target", "release", "rcv-est"))
    ap.add_argument("--json", action="store_true", help="print the timing as JSON")
    ap.add_argument("--compare", action="store_true",
                    help="also time `rcv-est fuse --no-smooth --gps-latency 0` and the default `rcv-est fuse` "
                         "on the log (best of 3 each), print the speed ratios and the largest "
                         "differences of the forward estimates")
    args = ap.parse_args()
    args.vehicle_given = args.vehicle is not None
    if not args.vehicle_given:
        args.vehicle = os.path.join(ROOT, "vehicles", "rcv.toml")

    t_start = time.perf_counter()
    cpu_start = time.process_time()
    cmd = [args.rcv_est, "fuse", "--print-config"] + (["--config", args.config] if args.config else [])
    cfg = tomllib.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    with open(args.vehicle, "rb") as f:
        veh = tomllib.load(f)
    if cfg["method"] != "rcv-est":
        sys.exit("filterpy_pipeline.py: only --method rcv-est is written")
    mnt = veh.get("mounting", {})
    antenna = mnt.get("gps_antenna_position_m", [0.0] * 3)

    # ---- read + pre-process (src/estimator/preprocess.rs) --------------------
    imu = read_csv(os.path.join(args.log, "imu.csv"))
    wh = read_csv(os.path.join(args.log, "wheels.csv"))
    st = read_csv(os.path.join(args.log, "steering.csv"))
    gps = read_csv(os.path.join(args.log, "gps.csv"))
    road = read_csv(os.path.join(args.log, "road.csv"))
    if imu is None or len(imu["t"]) < 2 or gps is None:
        sys.exit("filterpy_pipeline.py: needs imu.csv (two samples or more) and gps.csv")
    ay_cog, gz = imu_at_cog(imu, mnt)
    if road is not None:
        bank = np.interp(imu["t"], road["t"], road["bank"])
    else:
        bank = np.full_like(imu["t"], cfg["road"]["bank_rad"])
    imu_ay = ay_cog - G * np.sin(bank)
    if wh is None:
        wv = np.zeros((0, 4))
    elif "w_fl" in wh:
        wv = np.stack([wh[k] for k in ("w_fl", "w_fr", "w_rl", "w_rr")], axis=1) * veh["tyre_radius_m"]
    else:
        wv = np.stack([wh[k] for k in ("v_fl", "v_fr", "v_rl", "v_rr")], axis=1)
    lim = veh["max_steer_rad"]
    off = veh.get("steering_offset_rad", 0.0)
    if st is None:
        sd = np.zeros((0, 4))
        without_tyre_model(cfg)
    elif "d_fl" in st:
        sd = np.stack([st[k] for k in ("d_fl", "d_fr", "d_rl", "d_rr")], axis=1)
        sd[:, :2] -= off
        sd = np.clip(sd, -lim, lim)
        if not veh.get("four_wheel_steering", False):
            sd[:, 2:] = 0.0
    else:
        f = np.clip((st["sw"] - off) / veh["steering_ratio"], -lim, lim)
        sd = np.stack([f, f, 0 * f, 0 * f], axis=1)
    lat0, lon0 = gps["lat"][0], gps["lon"][0]
    h0 = gps["alt"][0] if "alt" in gps and not math.isnan(gps["alt"][0]) else 0.0
    ge, gn = to_enu(gps["lat"], gps["lon"], lat0, lon0, h0)
    n_gps = len(gps["t"])
    gcourse = [None if c is None else wrap_pi(math.radians(90.0 - c)) for c in column(gps, "course") or [None] * n_gps]
    gspeed = column(gps, "speed") or [None] * n_gps
    ghacc = column(gps, "hacc") or [None] * n_gps
    meas = cfg["measurement"]
    first_heading = initial_heading(ge, gn, gcourse, gspeed, ghacc, meas["min_speed_m_s"])
    heading0, heading0_sd = first_heading if first_heading is not None else (0.0, None)
    t_read = time.perf_counter()

    # ---- the speed-scale plan and the heading prior (src/estimator/mod.rs) ---
    has_speed = any(s is not None for s in gspeed)
    from_positions = not (has_speed and cfg["gps"]["use_speed"])
    sel = dict(cfg["states"])
    if from_positions:
        nav_scale_sd = NAV_SCALE_SD_WITH_SPEED if not sel["wheel_scale"] else cfg["initial"]["wheel_scale"]
        sel["wheel_scale"] = False
    else:
        nav_scale_sd = NAV_SCALE_SD_WITH_SPEED
    ini = dict(cfg["initial"])
    if heading0_sd is not None:
        ini["yaw"] = max(ini["yaw"], min(heading0_sd * cfg["gps"]["hacc_scale"], HEADING0_SD_MAX_RAD))
    anchored = cfg["gps"]["use_course"] and any(c is not None for c in gcourse)

    # ---- dynamics UKF (src/estimator/dynamics/, FullModel) -------------------
    vm = VehicleModel(veh, cfg["dynamics"])
    pr = cfg["process"]
    qd = np.array(
        [
            pr["vx"] ** 2,
            pr["vy"] ** 2,
            pr["yaw_rate"] ** 2,
            pr["yaw"] ** 2,
            pr["gyro_bias"] ** 2 if sel["gyro_bias"] else 0.0,
            pr["ay_bias"] ** 2 if sel["ay_bias"] else 0.0,
            pr["wheel_scale"] ** 2 if sel["wheel_scale"] else 0.0,
        ]
    )

    def fr(on, s):
        return s * s if on else FROZEN_VAR

    u = {"d": sd[0].copy() if len(sd) else np.zeros(4)}

    u["dp"] = u["d"]  # the steering of the interval being predicted

    def fx(x, dt):
        vy, r, psi = vm.integrate(x[0], x[1], x[2], x[3], u["dp"], dt)
        out = x.copy()
        out[1], out[2], out[3] = vy, r, wrap_pi(psi)
        return out

    def residual_x(a, b):
        d = a - b
        d[3] = wrap_pi(d[3])
        return d

    def add_x(x, dx):
        s = x + dx
        s[3] = wrap_pi(s[3])
        return s

    def mean_x(sigmas, wm):
        # Relative to the central point, as rcv-est forms it (alpha = 0.001
        # gives weights near -1e6: a plain weighted sum would cancel badly).
        c = sigmas[0]
        d = sigmas[1:] - c
        d[:, 3] = [wrap_pi(v) for v in d[:, 3]]
        return add_x(c, d.sum(axis=0) * wm[1])

    def mean_z_plain(sigmas, wm):
        c = sigmas[0]
        return c + (sigmas[1:] - c).sum(axis=0) * wm[1]

    def mean_z_angle(sigmas, wm):
        c = sigmas[0]
        d = np.array([[wrap_pi(v) for v in row] for row in (sigmas[1:] - c)])
        return np.array([wrap_pi(c[0] + d.sum(axis=0)[0] * wm[1])])

    def residual_angle(a, b):
        return np.array([wrap_pi(a[0] - b[0])])

    def sqrt_sym(p):
        return np.linalg.cholesky(0.5 * (p + p.T)).T  # upper factor: rows used as offsets

    pts = MerweScaledSigmaPoints(
        7, alpha=cfg["ukf"]["alpha"], beta=cfg["ukf"]["beta"], kappa=cfg["ukf"]["kappa"],
        sqrt_method=sqrt_sym, subtract=residual_x,
    )
    ukf = UnscentedKalmanFilter(
        dim_x=7, dim_z=1, dt=0.01, hx=lambda x: x[:1], fx=fx, points=pts,
        x_mean_fn=mean_x, z_mean_fn=mean_z_plain, residual_x=residual_x,
    )
    vx0 = float(np.mean(wv[0])) if len(wv) else 0.0
    ukf.x = np.array([vx0, 0.0, gz[0], heading0, 0.0, 0.0, 1.0])
    ukf.P = np.diag(
        [
            ini["vx"] ** 2, ini["vy"] ** 2, ini["yaw_rate"] ** 2, ini["yaw"] ** 2,
            fr(sel["gyro_bias"], ini["gyro_bias"]), fr(sel["ay_bias"], ini["ay_bias"]),
            fr(sel["wheel_scale"], ini["wheel_scale"]),
        ]
    )
    r_gyro = np.array([[meas["gyro_rad_s"] ** 2]])
    r_ay = np.array([[meas["ay_m_s2"] ** 2]])
    r_wheel = np.eye(4) * meas["wheel_m_s"] ** 2
    r_single = np.array([[meas["wheel_m_s"] ** 2]])
    r_speed = np.array([[meas["speed_m_s"] ** 2]])
    gate = cfg["gps"]["gate_nis_per_dof"] * 2.0

    fresh = {"v": False}  # FilterPy's predict leaves the sigma points of the new (x, P)

    def update(z, R, hx, angle=False, gate_nis=None):
        # Sigma points of the current (x, P): rcv-est redraws them per update.
        if not fresh["v"]:
            ukf.sigmas_f = pts.sigma_points(ukf.x, ukf.P)
        fresh["v"] = False
        ukf.residual_z = residual_angle if angle else np.subtract
        ukf.z_mean = mean_z_angle if angle else mean_z_plain
        ukf._dim_z = len(z)
        if gate_nis is not None:
            zs = np.array([hx(s) for s in ukf.sigmas_f])
            zm = ukf.z_mean(zs, ukf.Wm)
            dz = np.array([ukf.residual_z(v, zm) for v in zs])
            S = (dz.T * ukf.Wc) @ dz + R
            nu = ukf.residual_z(z, zm)
            if float(nu @ np.linalg.solve(S, nu)) > gate_nis:
                return
        ukf.update(z, R=R, hx=hx)
        ukf.x[3] = wrap_pi(ukf.x[3])
        ukf.P = 0.5 * (ukf.P + ukf.P.T)

    def h_ay(x):
        return np.array([vm.derivatives(x[0], x[1], x[2], u["d"])[2] + x[5]])

    def h_wheels(x):
        return vm.hub_speeds(x[0], x[1], x[2], u["d"]) / max(x[6], 0.5)

    def h_rear(x):
        h = h_wheels(x)
        return np.array([0.5 * (h[2] + h[3])])

    def antenna_velocity(x):
        # v + w x p at the GPS antenna (src/mounting.rs point_velocity).
        return x[0] - x[2] * antenna[1], x[1] + x[2] * antenna[0]

    def h_course(x):
        vx, vy = antenna_velocity(x)
        return np.array([wrap_pi(x[3] + math.atan2(vy, max(abs(vx), 0.1)))])

    def h_speed(x):
        return np.array([math.hypot(*antenna_velocity(x))])

    events = [(t, 0, i) for i, t in enumerate(st["t"])] if st is not None else []
    events += [(t, 1, i) for i, t in enumerate(wh["t"])] if wh is not None else []
    events += [(t, 2, i) for i, t in enumerate(imu["t"])]
    events += [(t, 3, i) for i, t in enumerate(gps["t"])]
    events.sort(key=lambda e: (e[0], e[1]))
    # Time of the next IMU sample or fix after each event (the next prediction).
    nxt = [math.inf] * len(events)
    cur = math.inf
    for k in range(len(events) - 1, -1, -1):
        nxt[k] = cur
        if events[k][1] >= 2:
            cur = events[k][0]
    n_imu = len(imu["t"])
    dyn = np.zeros((n_imu, 9))  # t, vx, vy, r, psi, sd_vx, sd_vy, sd_r, sd_psi
    k_imu = 0
    st_ = {"t": events[0][0], "int": np.zeros(4), "since": events[0][0], "changed": False}
    pending = []

    def advance(te):
        dt = te - st_["t"]
        if dt > 0.0:
            if st_["changed"]:
                u["dp"] = (st_["int"] + u["d"] * (te - st_["since"])) / dt
            else:
                u["dp"] = u["d"]
            st_["int"], st_["since"], st_["changed"] = np.zeros(4), te, False
            ukf.Q = np.diag(qd * dt)
            ukf.predict(dt=dt)
            fresh["v"] = True
            st_["t"] = te
        for j in pending:
            v = wv[j]
            if v[1] == v[0] and v[2] == v[0] and v[3] == v[0]:
                # One vehicle speed in all four columns: the rear pair's mean.
                update(v[:1], r_single, h_rear)
            else:
                update(v, r_wheel, h_wheels)
        pending.clear()

    for k, (te, kind, i) in enumerate(events):
        if kind == 0:
            if nxt[k] - te > HOLD_MAX_S:
                advance(te)
            if te > st_["t"]:
                st_["int"] = st_["int"] + u["d"] * (te - st_["since"])
                st_["since"], st_["changed"] = te, True
            u["d"] = sd[i]
        elif kind == 1:
            if nxt[k] - te > HOLD_MAX_S:
                advance(te)
            pending.append(i)
            if te - st_["t"] <= nxt[k] - te:
                advance(st_["t"])
        elif kind == 2:
            advance(te)
            update(np.array([gz[i]]), r_gyro, lambda x: np.array([x[2] + x[4]]))
            update(np.array([imu_ay[i]]), r_ay, h_ay)
            x, p = ukf.x, ukf.P
            dyn[k_imu] = [imu["t"][i], x[0], x[1], x[2], x[3],
                          math.sqrt(max(p[0, 0], 0)), math.sqrt(max(p[1, 1], 0)),
                          math.sqrt(max(p[2, 2], 0)), math.sqrt(max(p[3, 3], 0))]
            k_imu += 1
        else:
            advance(te)
            # A fix without a speed has its course judged by the filter's.
            sp = gspeed[i] if gspeed[i] is not None else float(h_speed(ukf.x)[0])
            if sp < meas["min_speed_m_s"]:
                continue
            if gcourse[i] is not None and cfg["gps"]["use_course"]:
                sdc = math.hypot(math.radians(meas["course_deg"]), meas["course_speed_m_s"] / sp)
                update(np.array([gcourse[i]]), np.array([[sdc * sdc]]), h_course, angle=True, gate_nis=gate)
            if gspeed[i] is not None and cfg["gps"]["use_speed"]:
                update(np.array([gspeed[i]]), r_speed, h_speed, gate_nis=gate)
    t_dyn = time.perf_counter()

    # ---- navigation KF (src/estimator/nav.rs) -------------------------------
    # x = [e, n, b_e, b_n, dpsi, ds, dr]: position, Gauss-Markov GPS bias,
    # the error of the dynamics heading (true heading = psi + dpsi), the
    # speed-scale error (true velocity = (1 + ds) v) and, without GPS
    # courses, the yaw-rate error driving dpsi.
    nav = cfg["nav"]
    if any(a != 0.0 for a in antenna[:2]):
        # The fixes moved from the antenna to the CoG by -R(psi) p, psi the
        # dynamics' yaw at the fix's time (src/estimator/mounting.rs).
        ge, gn = ge.copy(), gn.copy()
        for j, tg in enumerate(gps["t"]):
            m = int(np.searchsorted(dyn[:, 0], tg, side="right"))
            if m == 0:
                psi = dyn[0, 4]
            elif m >= n_imu:
                psi = dyn[-1, 4]
            else:
                a, b = dyn[m - 1], dyn[m]
                w = (tg - a[0]) / (b[0] - a[0]) if b[0] > a[0] else 0.0
                psi = a[4] + w * wrap_pi(b[4] - a[4])
            s, c = math.sin(psi), math.cos(psi)
            ge[j] -= c * antenna[0] - s * antenna[1]
            gn[j] -= s * antenna[0] + c * antenna[1]
    kf = KalmanFilter(dim_x=7, dim_z=2, dim_u=7)
    sd0 = nav["initial_sd_m"]
    bias_var = nav["gps_bias_sd_m"] ** 2 if nav["gps_bias"] else 1e-6
    kf.x = np.array([ge[0], gn[0], 0.0, 0.0, 0.0, 0.0, 0.0])
    kf.P = np.diag([sd0 * sd0 + 1e-6, sd0 * sd0 + 1e-6, bias_var, bias_var, dyn[0, 8] ** 2,
                    nav_scale_sd ** 2, 0.0 if anchored else cfg["initial"]["gyro_bias"] ** 2])
    kf.H = np.zeros((2, 7))
    kf.H[0, 0] = kf.H[1, 1] = 1.0
    if nav["gps_bias"]:
        kf.H[0, 2] = kf.H[1, 3] = 1.0
    kf.B = np.eye(7)
    # R: the fix's white error only (sd^2 minus the bias variance the
    # Gauss-Markov states carry), at least (0.2 sd)^2.
    sb2 = nav["gps_bias_sd_m"] ** 2 if nav["gps_bias"] else 0.0
    q_scale = pr["wheel_scale"] ** 2
    q_rate = pr["gyro_bias"] ** 2

    def nav_predict(a, b, dt):
        if dt <= 0.0:
            return
        psi = a[4] + 0.5 * wrap_pi(b[4] - a[4])
        v = np.array([0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])])
        # Extended KF: p <- p + (1 + ds) R(psi + dpsi + dr dt/2) v dt
        # linearised at the current estimate.
        x = kf.x
        rate_arm = 0.0 if anchored else 0.5 * dt
        psi_hat = psi + x[4] + rate_arm * x[6]
        k = 1.0 + x[5]
        s, c = math.sin(psi_hat), math.cos(psi_hat)
        rot = np.array([[c, -s], [s, c]])
        d = rot @ v * dt
        dpsi = np.array([[-s, -c], [c, -s]]) @ v * dt * k  # d(position)/d(dpsi)
        step = d * k - (dpsi * (x[4] + rate_arm * x[6]) + d * x[5])
        sv = np.diag([a[5] ** 2, a[6] ** 2])
        qp = rot @ sv @ rot.T * dt * dt + np.eye(2) * nav["position_noise"] ** 2 * dt
        phi = math.exp(-dt / nav["gps_bias_tau_s"])
        qb = nav["gps_bias_sd_m"] ** 2 * (1 - phi * phi) if nav["gps_bias"] else 0.0
        phi_psi = math.exp(-dt / HEADING_ERROR_TAU_S) if anchored else 1.0
        va, vb = a[8] ** 2, b[8] ** 2
        F = np.eye(7)
        F[2, 2] = F[3, 3] = phi
        F[0, 4], F[1, 4] = dpsi
        F[4, 4] = phi_psi
        F[0, 5], F[1, 5] = d
        q = np.zeros((7, 7))
        q[:2, :2] = qp
        q[2, 2] = q[3, 3] = qb
        q[4, 4] = (1.0 - phi_psi * phi_psi) * vb + max(vb - va, 0.0)
        q[5, 5] = q_scale * dt
        if not anchored:
            F[4, 6] = dt
            F[0, 6], F[1, 6] = rate_arm * dpsi
            q[6, 6] = q_rate * dt
        kf.F = F
        kf.Q = q
        kf.predict(u=np.array([step[0], step[1], 0.0, 0.0, 0.0, 0.0, 0.0]))
        kf.P = 0.5 * (kf.P + kf.P.T)

    def point():
        p = kf.P
        return [kf.x[0], kf.x[1], p[0, 0], p[0, 1], p[1, 1], kf.x[5], kf.x[4], max(p[4, 4], 0.0), kf.x[6]]

    # e, n, var_e, cov_en, var_n, ds, dpsi, var_dpsi, dr
    en = np.zeros((n_imu, 9))
    gi = int(np.searchsorted(gps["t"], dyn[0, 0], side="left"))
    consecutive = 0
    en[0] = point()
    for k in range(1, n_imu):
        a, b = dyn[k - 1], dyn[k]
        tt = a[0]
        while gi < n_gps and gps["t"][gi] <= b[0]:
            tg = gps["t"][gi]
            nav_predict(a, b, tg - tt)
            tt = tg
            sdg = max(ghacc[gi] * cfg["gps"]["hacc_scale"] if ghacc[gi] is not None else cfg["gps"]["sigma_m"], 0.01)
            R = np.eye(2) * max(sdg * sdg - sb2, 0.04 * sdg * sdg)
            z = np.array([ge[gi], gn[gi]])
            gi += 1
            S = kf.H @ kf.P @ kf.H.T + R
            nu = z - kf.H @ kf.x
            nis = float(nu @ np.linalg.solve(S, nu))
            if not math.isfinite(nis):
                continue  # a numerical failure: neither used nor counted as a rejection
            if nis <= gate:
                kf.update(z, R=R)
                consecutive = 0
            else:
                consecutive += 1
                if consecutive > cfg["gps"]["max_consecutive_rejects"]:
                    # Re-acquire: the estimate, not the fixes, is off.
                    extra = float(nu @ nu) + 4.0 * sdg * sdg
                    kf.P[0, 0] += extra
                    kf.P[1, 1] += extra
                    kf.update(z, R=R)
                    consecutive = 0
        nav_predict(a, b, b[0] - tt)
        en[k] = point()
    t_nav = time.perf_counter()

    # ---- write (src/estimator/mod.rs estimate_row) ---------------------------
    out = args.output or os.path.join(args.log, "filterpy_estimates.csv")
    ch, sh = math.cos(heading0), math.sin(heading0)
    x_loc = ch * en[:, 0] + sh * en[:, 1]
    y_loc = -sh * en[:, 0] + ch * en[:, 1]
    # Velocities scaled by (1 + ds) when the scale comes from the positions.
    ks = 1.0 + (en[:, 5] if from_positions else 0.0)
    speed = np.hypot(dyn[:, 1], dyn[:, 2])
    beta = np.where(speed > 0.5, np.arctan2(dyn[:, 2], dyn[:, 1]), 0.0)
    if anchored:
        yaw_enu = np.degrees([wrap_pi(p) for p in dyn[:, 4]])  # ENU, as rcv-est's yaw column
        yaw_rate, sd_yaw = dyn[:, 3], dyn[:, 8]
    else:
        yaw_enu = np.degrees([wrap_pi(p + q) for p, q in zip(dyn[:, 4], en[:, 6])])
        yaw_rate = dyn[:, 3] + en[:, 8]
        sd_yaw = np.where(en[:, 7] > 0.0, np.sqrt(en[:, 7]), dyn[:, 8])
    # The ENU position covariance rotated into the Local frame.
    var_x = ch * ch * en[:, 2] + 2.0 * ch * sh * en[:, 3] + sh * sh * en[:, 4]
    var_y = sh * sh * en[:, 2] - 2.0 * ch * sh * en[:, 3] + ch * ch * en[:, 4]
    vy, sd_vy = ks * dyn[:, 2], ks * dyn[:, 6]
    if st is None:
        vy, sd_vy, beta = (np.full(n_imu, np.nan) for _ in range(3))  # side slip not estimated
    table = np.column_stack([dyn[:, 0], x_loc, y_loc, yaw_enu, ks * dyn[:, 1], vy, yaw_rate, beta,
                             np.sqrt(np.maximum(var_x, 0.0)), np.sqrt(np.maximum(var_y, 0.0)),
                             np.degrees(sd_yaw), ks * dyn[:, 5], sd_vy, dyn[:, 7]])
    np.savetxt(out, table, delimiter=",", fmt="%.6f",
               header="t,x,y,yaw,vx,vy,yaw_rate,beta,sd_x,sd_y,sd_yaw,sd_vx,sd_vy,sd_yaw_rate", comments="")
    t_end = time.perf_counter()
    cpu_total = time.process_time() - cpu_start
    res = {
        "cpu_s": cpu_total,
        "steps": n_imu,
        "total_s": t_end - t_start,
        "read_s": t_read - t_start,
        "dynamics_s": t_dyn - t_read,
        "nav_s": t_nav - t_dyn,
        "write_s": t_end - t_nav,
        "steps_per_s": n_imu / (t_end - t_start),
        "output": out,
    }
    if args.compare:
        res.update(compare(args, out, n_imu, res["total_s"], cpu_total))
    if args.json:
        print(json.dumps(res))
    else:
        print(
            f"{n_imu} IMU steps in {res['total_s']:.2f} s: {res['steps_per_s']:.0f} steps/s "
            f"(read {res['read_s']:.2f} s, dynamics UKF {res['dynamics_s']:.2f} s, nav KF {res['nav_s']:.2f} s, "
            f"write {res['write_s']:.2f} s) -> {out}"
        )


def compare(args, fp_out, steps, fp_total, fp_cpu):
    """Times rcv-est's forward filter and its default run on the same log; diffs the forward estimates."""
    import resource
    import tempfile

    # The same vehicle and configuration as the replica's.
    same = ["--vehicle", args.vehicle] if args.vehicle_given else []
    same += ["--config", args.config] if args.config else []

    def timed(extra, d):
        """Best wall and best CPU time of 3 runs of `rcv-est fuse LOG extra`."""
        best = best_cpu = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            subprocess.run([args.rcv_est, "-q", "fuse", args.log, *same, *extra, "-o", d, "--force"], check=True)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            best = min(best, time.perf_counter() - t0)
            best_cpu = min(best_cpu, r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
        return best, best_cpu

    with tempfile.TemporaryDirectory() as d:
        best, best_cpu = timed(["--no-smooth", "--gps-latency", "0"], d)
        ours = np.genfromtxt(os.path.join(d, "estimates.csv"), delimiter=",", names=True)
        with open(os.path.join(d, "summary.json")) as f:
            summary = json.load(f)
        # The default run (latency estimated, self-repair probe, smoothed):
        # what users run, against FilterPy's forward-only pipeline.
        best_def, best_def_cpu = timed([], d)
    theirs = np.genfromtxt(fp_out, delimiter=",", names=True)
    diffs = {}
    for k in ("x", "y", "yaw", "vx", "vy", "yaw_rate", "beta", "sd_x", "sd_y", "sd_yaw", "sd_vx", "sd_vy",
              "sd_yaw_rate"):
        dd = np.abs(ours[k] - theirs[k])
        if k == "yaw":
            dd = np.abs((ours[k] - theirs[k] + 180.0) % 360.0 - 180.0)
        # An empty cell (side slip of a log without steering) on both sides agrees.
        both = np.isnan(ours[k]) & np.isnan(theirs[k])
        diffs[k] = float(np.max(np.where(both, 0.0, np.where(np.isnan(dd), np.inf, dd))))
    ratio = fp_total / best
    ratio_cpu = fp_cpu / max(best_cpu, 1e-3)
    print(f"rcv-est fuse --no-smooth --gps-latency 0: {steps} steps in {best:.3f} s wall, {best_cpu:.3f} s CPU "
          f"= {steps / best:.0f} steps/s wall, {steps / max(best_cpu, 1e-3):.0f} steps/s CPU "
          f"(best of 3, process start, read and write included)")
    print(f"rcv-est fuse (default: latency estimated, smoothed): {best_def:.3f} s wall, {best_def_cpu:.3f} s CPU "
          f"(best of 3)")
    print(f"FilterPy: {fp_total:.2f} s wall, {fp_cpu:.2f} s CPU")
    print(f"speed ratio rcv-est / FilterPy = {ratio:.0f}x by wall time, {ratio_cpu:.0f}x by CPU time")
    ratio_def = fp_total / best_def
    ratio_def_cpu = fp_cpu / max(best_def_cpu, 1e-3)
    print(f"speed ratio rcv-est default run / FilterPy (forward only) = {ratio_def:.0f}x by wall time, "
          f"{ratio_def_cpu:.0f}x by CPU time")
    if "repair" in summary:
        # Not replicated: the outputs are then not comparable.
        print(f"note: rcv-est's self-repair changed the run ({summary['repair']}); the replica runs the "
              f"configuration as it is")
    print("largest |rcv-est - FilterPy| per column: " + ", ".join(f"{k} {v:.2g}" for k, v in diffs.items()))
    return {"rcv_est_s": best, "rcv_est_cpu_s": best_cpu, "ratio_cpu": ratio_cpu, "rcv_est_steps_per_s": steps / best, "ratio": ratio,
            "rcv_est_default_s": best_def, "rcv_est_default_cpu_s": best_def_cpu, "ratio_default": ratio_def,
            "ratio_default_cpu": ratio_def_cpu, "max_abs_diff": diffs}


if __name__ == "__main__":
    main()
