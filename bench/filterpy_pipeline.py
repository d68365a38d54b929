#!/usr/bin/env python3
"""bench/filterpy_pipeline.py: rcv-est's forward pipeline written with FilterPy.

Why: the speed reference of issue 7 ("rcv-est >= 300x faster than the same
pipeline in FilterPy"). It reads the same CSV log directory (SPEC section 2),
runs the same filters with the same parameters, writes an estimates CSV, and
prints IMU steps per second. docs/performance.md lists what it does and does
not replicate; in short:

- replicated: pre-processing (bank correction from road.csv, wheel angular
  speed x tyre radius, road-wheel angles clamped to the steering limit, GPS
  to ENU with the exact WGS-84 transforms, NMEA course to ENU yaw, initial
  heading); the 7-state dynamics UKF x = [vx, vy, r, psi, b_g, b_ay, k_w]
  with MerweScaledSigmaPoints(alpha=0.001, beta=2, kappa=0), the
  double-track linear-tyre model blended with the kinematic model at low
  speed, Heun sub-steps, the measurement models (gyro, lateral
  accelerometer, four wheel hub speeds / k_w, GPS course and speed with NIS
  gates); the multi-rate event loop as src/estimator/dynamics.rs runs it
  (predict to each IMU sample's and fix's stamp; a steering change inside
  an interval enters its prediction as the time average of the held
  angles; a wheel sample is an update at the nearer of the last and next
  prediction stamps; within HOLD_MAX_S, else at its own stamp; sigma points
  redrawn for every update as rcv-est does); the 5-state navigation KF of
  src/estimator/nav.rs, x = [e, n, b_e, b_n, dpsi]: position, Gauss-Markov
  GPS bias, and the dynamics heading error dpsi as a Gauss-Markov state
  (tau 5 s) whose stationary sd is the UKF's own sd_psi, entering the
  position through F = R'(psi) v dt; the same Q, R = max(hacc^2 - sd_b^2,
  0.04 hacc^2) (the fix's white error only), NIS gate, re-acquisition
  after consecutive rejections, and the same predict/update order (to each
  fix, then to each dynamics state); the position covariance rotated into
  the Local frame with its east-north term;
- not replicated: the GPS latency estimation (run rcv-est with
  --gps-latency 0 to compare), the RTS smoothers, covariance repair by
  eigenvalue clamping (here: symmetrisation only), innovations.csv,
  summary.json and the lat/lon columns of the output.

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
HOLD_MAX_S = 0.02  # src/estimator/dynamics.rs
HEADING_ERROR_TAU_S = 5.0  # correlation time of the nav KF's dpsi, s (src/estimator/nav.rs)
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def wrap_pi(a):
    """Angle wrapped to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def read_csv(path):
    """A CSV stream as a dict of column -> numpy array (None if the file is absent)."""
    if not os.path.exists(path):
        return None
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {h: data[:, i] for i, h in enumerate(header)}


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


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("log")
    ap.add_argument("-o", "--output", default=None)
    ap.add_argument("--config", default=None, help="rcv-est config TOML (default: rcv-est's defaults)")
    ap.add_argument("--vehicle", default=os.path.join(ROOT, "vehicles", "rcv.toml"))
    ap.add_argument("--rcv-est", default=os.path.join(ROOT, "target", "release", "rcv-est"))
    ap.add_argument("--json", action="store_true", help="print the timing as JSON")
    ap.add_argument("--compare", action="store_true",
                    help="also time `rcv-est fuse --no-smooth --gps-latency 0` and the default `rcv-est fuse` "
                         "on the log (best of 3 each), print the speed ratios and the largest "
                         "differences of the forward estimates")
    args = ap.parse_args()

    t_start = time.perf_counter()
    cpu_start = time.process_time()
    cmd = [args.rcv_est, "fuse", "--print-config"] + (["--config", args.config] if args.config else [])
    cfg = tomllib.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    with open(args.vehicle, "rb") as f:
        veh = tomllib.load(f)

    # ---- read + pre-process (src/estimator/preprocess.rs) --------------------
    imu = read_csv(os.path.join(args.log, "imu.csv"))
    wh = read_csv(os.path.join(args.log, "wheels.csv"))
    st = read_csv(os.path.join(args.log, "steering.csv"))
    gps = read_csv(os.path.join(args.log, "gps.csv"))
    road = read_csv(os.path.join(args.log, "road.csv"))
    if road is not None:
        bank = np.interp(imu["t"], road["t"], road["bank"])
    else:
        bank = np.full_like(imu["t"], cfg["road"]["bank_rad"])
    imu_ay = imu["ay"] - G * np.sin(bank)
    if "w_fl" in wh:
        wv = np.stack([wh[k] for k in ("w_fl", "w_fr", "w_rl", "w_rr")], axis=1) * veh["tyre_radius_m"]
    else:
        wv = np.stack([wh[k] for k in ("v_fl", "v_fr", "v_rl", "v_rr")], axis=1)
    lim = veh["max_steer_rad"]
    if "d_fl" in st:
        sd = np.clip(np.stack([st[k] for k in ("d_fl", "d_fr", "d_rl", "d_rr")], axis=1), -lim, lim)
        if not veh.get("four_wheel_steering", False):
            sd[:, 2:] = 0.0
    else:
        f = np.clip(st["sw"] / veh["steering_ratio"], -lim, lim)
        sd = np.stack([f, f, 0 * f, 0 * f], axis=1)
    lat0, lon0 = gps["lat"][0], gps["lon"][0]
    h0 = gps["alt"][0] if "alt" in gps else 0.0
    ge, gn = to_enu(gps["lat"], gps["lon"], lat0, lon0, h0)
    gcourse = np.array([wrap_pi(math.radians(90.0 - c)) for c in gps["course"]]) if "course" in gps else None
    gspeed = gps.get("speed")
    ghacc = gps.get("hacc")
    meas = cfg["measurement"]
    heading0 = 0.0
    for i in range(len(gps["t"])):
        if gspeed is not None and gcourse is not None and gspeed[i] >= meas["min_speed_m_s"]:
            heading0 = gcourse[i]
            break
    t_read = time.perf_counter()

    # ---- dynamics UKF (src/estimator/dynamics.rs, FullModel) -----------------
    vm = VehicleModel(veh, cfg["dynamics"])
    pr, ini, sel = cfg["process"], cfg["initial"], cfg["states"]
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

    u = {"d": sd[0].copy()}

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
    vx0 = float(np.mean(wv[0]))
    ukf.x = np.array([vx0, 0.0, imu["gz"][0], heading0, 0.0, 0.0, 1.0])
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

    events = [(t, 0, i) for i, t in enumerate(st["t"])]
    events += [(t, 1, i) for i, t in enumerate(wh["t"])]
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
            update(wv[j], r_wheel, h_wheels)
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
            update(np.array([imu["gz"][i]]), r_gyro, lambda x: np.array([x[2] + x[4]]))
            update(np.array([imu_ay[i]]), r_ay, h_ay)
            x, p = ukf.x, ukf.P
            dyn[k_imu] = [imu["t"][i], x[0], x[1], x[2], x[3],
                          math.sqrt(max(p[0, 0], 0)), math.sqrt(max(p[1, 1], 0)),
                          math.sqrt(max(p[2, 2], 0)), math.sqrt(max(p[3, 3], 0))]
            k_imu += 1
        else:
            advance(te)
            if gspeed is None or gspeed[i] < meas["min_speed_m_s"]:
                continue
            sp = gspeed[i]
            if gcourse is not None:
                sdc = math.hypot(math.radians(meas["course_deg"]), meas["course_speed_m_s"] / sp)
                update(np.array([gcourse[i]]), np.array([[sdc * sdc]]),
                       lambda x: np.array([wrap_pi(x[3] + math.atan2(x[1], max(abs(x[0]), 0.1)))]),
                       angle=True, gate_nis=gate)
            update(np.array([sp]), r_speed, lambda x: np.array([math.hypot(x[0], x[1])]), gate_nis=gate)
    t_dyn = time.perf_counter()

    # ---- navigation KF (src/estimator/nav.rs) -------------------------------
    # x = [e, n, b_e, b_n, dpsi]: position, Gauss-Markov GPS bias, and the
    # error of the dynamics heading (true heading = psi + dpsi), a
    # Gauss-Markov state whose stationary sd is the UKF's own sd_psi.
    nav = cfg["nav"]
    kf = KalmanFilter(dim_x=5, dim_z=2, dim_u=5)
    sd0 = nav["initial_sd_m"]
    bias_var = nav["gps_bias_sd_m"] ** 2 if nav["gps_bias"] else 1e-6
    kf.x = np.array([ge[0], gn[0], 0.0, 0.0, 0.0])
    kf.P = np.diag([sd0 * sd0 + 1e-6, sd0 * sd0 + 1e-6, bias_var, bias_var, dyn[0, 8] ** 2])
    kf.H = np.zeros((2, 5))
    kf.H[0, 0] = kf.H[1, 1] = 1.0
    if nav["gps_bias"]:
        kf.H[0, 2] = kf.H[1, 3] = 1.0
    kf.B = np.eye(5)
    # R: the fix's white error only (hacc^2 minus the bias variance the
    # Gauss-Markov states carry), at least (0.2 hacc)^2.
    sb2 = nav["gps_bias_sd_m"] ** 2 if nav["gps_bias"] else 0.0
    tau_psi = HEADING_ERROR_TAU_S

    def nav_predict(a, b, dt):
        if dt <= 0.0:
            return
        psi = a[4] + 0.5 * wrap_pi(b[4] - a[4])
        vx, vy = 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])
        s, c = math.sin(psi), math.cos(psi)
        rot = np.array([[c, -s], [s, c]])
        v = np.array([vx, vy])
        d = rot @ v * dt
        dpsi = np.array([[-s, -c], [c, -s]]) @ v * dt  # d(position)/d(dpsi)
        sv = np.diag([a[5] ** 2, a[6] ** 2])
        qp = rot @ sv @ rot.T * dt * dt + np.eye(2) * nav["position_noise"] ** 2 * dt
        phi = math.exp(-dt / nav["gps_bias_tau_s"])
        qb = nav["gps_bias_sd_m"] ** 2 * (1 - phi * phi) if nav["gps_bias"] else 0.0
        phi_psi = math.exp(-dt / tau_psi)
        va, vb = a[8] ** 2, b[8] ** 2
        q_psi = (1.0 - phi_psi * phi_psi) * vb + max(vb - va, 0.0)
        F = np.diag([1.0, 1.0, phi, phi, phi_psi])
        F[0, 4], F[1, 4] = dpsi
        kf.F = F
        q = np.zeros((5, 5))
        q[:2, :2] = qp
        q[2, 2] = q[3, 3] = qb
        q[4, 4] = q_psi
        kf.Q = q
        kf.predict(u=np.array([d[0], d[1], 0.0, 0.0, 0.0]))
        kf.P = 0.5 * (kf.P + kf.P.T)

    en = np.zeros((n_imu, 5))  # e, n, var_e, cov_en, var_n
    gi = int(np.searchsorted(gps["t"], dyn[0, 0], side="left"))
    consecutive = 0
    en[0] = [kf.x[0], kf.x[1], kf.P[0, 0], kf.P[0, 1], kf.P[1, 1]]
    for k in range(1, n_imu):
        a, b = dyn[k - 1], dyn[k]
        tt = a[0]
        while gi < len(gps["t"]) and gps["t"][gi] <= b[0]:
            tg = gps["t"][gi]
            nav_predict(a, b, tg - tt)
            tt = tg
            sdg = max(ghacc[gi] if ghacc is not None else cfg["gps"]["sigma_m"], 0.01)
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
        en[k] = [kf.x[0], kf.x[1], kf.P[0, 0], kf.P[0, 1], kf.P[1, 1]]
    t_nav = time.perf_counter()

    # ---- write ---------------------------------------------------------------
    out = args.output or os.path.join(args.log, "filterpy_estimates.csv")
    ch, sh = math.cos(heading0), math.sin(heading0)
    x_loc = ch * en[:, 0] + sh * en[:, 1]
    y_loc = -sh * en[:, 0] + ch * en[:, 1]
    speed = np.hypot(dyn[:, 1], dyn[:, 2])
    beta = np.where(speed > 0.5, np.arctan2(dyn[:, 2], dyn[:, 1]), 0.0)
    yaw_enu = np.degrees([wrap_pi(p) for p in dyn[:, 4]])  # ENU, as rcv-est's yaw column
    # The ENU position covariance rotated into the Local frame.
    var_x = ch * ch * en[:, 2] + 2.0 * ch * sh * en[:, 3] + sh * sh * en[:, 4]
    var_y = sh * sh * en[:, 2] - 2.0 * ch * sh * en[:, 3] + ch * ch * en[:, 4]
    table = np.column_stack([dyn[:, 0], x_loc, y_loc, yaw_enu, dyn[:, 1], dyn[:, 2], dyn[:, 3], beta,
                             np.sqrt(np.maximum(var_x, 0.0)), np.sqrt(np.maximum(var_y, 0.0)), np.degrees(dyn[:, 8]), dyn[:, 5], dyn[:, 6], dyn[:, 7]])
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

    def timed(extra, d):
        """Best wall and best CPU time of 3 runs of `rcv-est fuse LOG extra`."""
        best = best_cpu = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            subprocess.run([args.rcv_est, "-q", "fuse", args.log, *extra, "-o", d, "--force"], check=True)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            best = min(best, time.perf_counter() - t0)
            best_cpu = min(best_cpu, r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
        return best, best_cpu

    with tempfile.TemporaryDirectory() as d:
        best, best_cpu = timed(["--no-smooth", "--gps-latency", "0"], d)
        ours = np.genfromtxt(os.path.join(d, "estimates.csv"), delimiter=",", names=True)
        # The default run (latency estimated, self-repair probe, smoothed):
        # what users run, against FilterPy's forward-only pipeline.
        best_def, best_def_cpu = timed([], d)
    theirs = np.genfromtxt(fp_out, delimiter=",", names=True)
    diffs = {}
    for k in ("x", "y", "yaw", "vx", "vy", "yaw_rate", "beta", "sd_x", "sd_y", "sd_yaw", "sd_vx", "sd_vy",
              "sd_yaw_rate"):
        dd = ours[k] - theirs[k]
        if k == "yaw":
            dd = (dd + 180.0) % 360.0 - 180.0
        diffs[k] = float(np.max(np.abs(dd)))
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
    print("largest |rcv-est - FilterPy| per column: " + ", ".join(f"{k} {v:.2g}" for k, v in diffs.items()))
    return {"rcv_est_s": best, "rcv_est_cpu_s": best_cpu, "ratio_cpu": ratio_cpu, "rcv_est_steps_per_s": steps / best, "ratio": ratio,
            "rcv_est_default_s": best_def, "rcv_est_default_cpu_s": best_def_cpu, "ratio_default": ratio_def,
            "ratio_default_cpu": ratio_def_cpu, "max_abs_diff": diffs}


if __name__ == "__main__":
    main()
