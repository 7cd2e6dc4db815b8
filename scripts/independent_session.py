#!/usr/bin/env python3
"""Write a balance session with a generator independent of comzmp's simulator (issue 13).

Nothing here calls comzmp: the closed loop is integrated in Python by fixed-step classical RK4 at
2 kHz, the delayed state taken from the stored history by linear interpolation, a first-order ZMP
lag as a third state, the OU disturbance advanced exactly per step; the protocol is written anew
(motion types (a), (c), (d), (e) with a ladder hold and a push tuned by bisection, or push-back
trials); the plates follow the documented C3D TYPE 2 convention with a layout of its own (feet
centres +-0.10 m, plates +-0.27 m, ladder plate at 0.9 m, ORIGIN 35 mm deep); the files are written
by ezc3d. A session.toml in the documented schema and a truth.json in the shape of `comzmp
simulate`'s go beside the trials.

Usage: python3 scripts/independent_session.py OUT_DIR [--seed S] [--protocol paper|push|full]
         [--trials-per-type N] [--delay-s D] [--lag-s L] [--ou-sd A] [--reference-sd S] [--noise X]
       python3 scripts/independent_session.py check OUT_DIR RESULTS.json
         (for each parameter `identified` in the results: the truth inside its interval; prints the
         accuracy and status table; exit 1 on a confident-wrong parameter)
"""
import argparse
import json
import math
import sys
from pathlib import Path

import ezc3d
import numpy as np

G = 9.80665  # m/s^2 (comzmp's model uses 9.8: the physical omega Fz/(m z) does not depend on it)
H = 1.0 / 2000.0  # integrator step (s)
ANALOG_HZ, POINT_HZ = 1000.0, 200.0
FEET = (-0.10, 0.10)  # foot centres (m, lateral)
PLATES = (-0.27, 0.27, 0.90)  # plate centres (m, lateral); the ladder plate moves to the lean side
HALF = (0.25, 0.30)  # plate half sizes (m): lateral, antero-posterior
DEPTH = 0.035  # transducer origin below the surface (m)
LADDER_N = 120.0


def subject(rng):
    """A random subject: poles real, complex or nearly repeated; asymmetric limits."""
    omega = rng.uniform(2.2, 3.4)
    kind = rng.integers(3)
    if kind == 0:
        q1, q2 = rng.uniform(0.5, 0.8), rng.uniform(1.2, 1.8)
        k1, k2 = q1 * q2 + 1.0, (q1 + q2) / omega
    elif kind == 1:
        re, im = rng.uniform(0.5, 0.8), rng.uniform(0.3, 0.8)
        k1, k2 = re * re + im * im + 1.0, 2.0 * re / omega
    else:
        q = rng.uniform(0.9, 1.1)
        k1, k2 = (q - 0.02) * (q + 0.02) + 1.0, 2.0 * q / omega
    return dict(mass_kg=rng.uniform(45, 110), omega=omega, zmp_min_m=-rng.uniform(0.12, 0.2),
                zmp_max_m=rng.uniform(0.12, 0.2), k1=k1, k2=k2)


class Loop:
    """The closed loop xdd = w^2 (x - xZ) + a + F/m, T xZ' = sat(cmd(t - tau)) - xZ."""

    def __init__(self, s, delay, lag):
        self.s, self.delay, self.lag = s, delay, lag
        self.w2 = s["omega"] ** 2

    def sat(self, c):
        return min(max(c, self.s["zmp_min_m"]), self.s["zmp_max_m"])

    def cmd(self, x, v, ref):
        return ref + self.s["k1"] * (x - ref) + self.s["k2"] * v

    def run(self, x0, t_end, ref_of, force_of, stop=None, ou=(0.0, 0.5), rng=None):
        """Integrate from rest at x0 (the ZMP at its command). `ref_of(t, state)` gives the
        reference, `force_of(t)` the external force (N); `stop(t, x, v)` ends early. Returns per
        step: t, x, v, zmp, accel (without the external force), force."""
        n = int(round(t_end / H))
        hx, hv = np.empty(n + 1), np.empty(n + 1)
        out = np.empty((n + 1, 6))
        x, v = x0, 0.0
        z = self.sat(self.cmd(x0, 0.0, ref_of(0.0, None)))
        a_bar, sd, theta = 0.0, ou[0], ou[1]
        decay = math.exp(-H / theta) if sd > 0 else 0.0
        m = self.s["mass_kg"]

        def delayed(tq, k, xs, vs):
            # The state at time tq <= the current step start k*H, from the history (before the
            # trial: at rest at x0).
            if self.delay <= 0.0:
                return xs, vs
            u = (tq - self.delay) / H
            if u <= 0:
                return x0, 0.0
            i = int(u)
            f = u - i
            if i >= k:
                return hx[k], hv[k]
            return hx[i] + f * (hx[i + 1] - hx[i]), hv[i] + f * (hv[i + 1] - hv[i])

        last = n
        for k in range(n + 1):
            t = k * H
            hx[k], hv[k] = x, v
            ref = ref_of(t, (x, v))
            dx_, dv_ = delayed(t, k, x, v)
            target = self.sat(self.cmd(dx_, dv_, ref))
            zmp_now = z if self.lag > 0 else target
            acc = self.w2 * (x - zmp_now) + a_bar
            out[k] = (t, x, v, zmp_now, acc, force_of(t))
            if (stop is not None and stop(t, x, v)) or k == n:
                last = k
                break

            def f(tt, xx, vv, zz):
                px, pv = delayed(tt, k, xx, vv)
                tgt = self.sat(self.cmd(px, pv, ref))
                zm = zz if self.lag > 0 else tgt
                dz = (tgt - zz) / self.lag if self.lag > 0 else 0.0
                return vv, self.w2 * (xx - zm) + a_bar + force_of(tt) / m, dz

            k1 = f(t, x, v, z)
            k2 = f(t + H / 2, x + H / 2 * k1[0], v + H / 2 * k1[1], z + H / 2 * k1[2])
            k3 = f(t + H / 2, x + H / 2 * k2[0], v + H / 2 * k2[1], z + H / 2 * k2[2])
            k4 = f(t + H, x + H * k3[0], v + H * k3[1], z + H * k3[2])
            x += H / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v += H / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            z += H / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
            if sd > 0:
                a_bar = a_bar * decay + sd * math.sqrt(1 - decay * decay) * rng.standard_normal()
        return out[: last + 1]


def trial(loop, motion, side, ref, rng, ou):
    """One trial: (steps, valid start time s, ladder side)."""
    s = loop.s
    w = s["omega"]
    edge = s["zmp_max_m"] if side > 0 else s["zmp_min_m"]
    opp = s["zmp_min_m"] if side > 0 else s["zmp_max_m"]
    caught = lambda t, x, v: abs(x) >= 0.5  # noqa: E731
    if motion == "a":
        x0 = ref + side * rng.uniform(0.3, 0.8) * abs(edge - ref)
        steps = loop.run(x0, 5.0, lambda t, st: x0 if t < 1.0 else ref, lambda t: 0.0,
                         ou=ou, rng=rng)
        return steps, 1.0
    if motion == "c":
        margin = rng.uniform(0.01, 0.04)
        state = {"back": None}

        def r(t, st):
            if state["back"] is None and st is not None and side * (st[0] + st[1] / w - edge) >= margin:
                state["back"] = t
            return ref if (t < 0.5 or state["back"] is not None) else ref + side * 0.8

        steps = loop.run(ref, 6.0, r, lambda t: 0.0, stop=caught, ou=ou, rng=rng)
        return steps, state["back"] if state["back"] is not None else 0.5
    if motion in ("d", "e"):
        x0 = edge + side * rng.uniform(0.04, 0.10)
        hold = -s["mass_kg"] * w * w * (x0 - edge)
        t0, dur = 0.5, rng.uniform(0.35, 0.6)
        target = (ref + rng.uniform(0.2, 0.7) * (opp - ref)) if motion == "d" else \
            edge + side * rng.uniform(0.01, 0.04)

        def force(amp):
            def fo(t):
                if t < t0:
                    return hold
                u = (t - t0) / dur
                return hold * (1 - u) - side * amp * math.sin(math.pi * u) if u < 1 else 0.0
            return fo

        def xi_at_release(amp):
            st = loop.run(x0, t0 + dur, lambda t, _: ref, force(amp))
            return st[-1, 1] + st[-1, 2] / w

        lo, hi = 0.0, 3.0 * s["mass_kg"] * G
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            # side * xi falls as the push grows.
            if side * (xi_at_release(mid) - target) > 0:
                lo = mid
            else:
                hi = mid
        steps = loop.run(x0, t0 + dur + 3.5, lambda t, _: ref, force(0.5 * (lo + hi)),
                         stop=lambda t, x, v: t > t0 + dur and caught(t, x, v), ou=ou, rng=rng)
        return steps, t0 + dur
    # Push-back: three unmeasured half-sine pushes of 0.25 s while standing at the reference.
    pushes = [(t, rng.choice([-1, 1]) * rng.uniform(0.04, 0.1) * s["mass_kg"] * G) for t in (1.5, 4.5, 7.5)]

    def push(t):
        for t0, amp in pushes:
            if t0 <= t < t0 + 0.25:
                return amp * math.sin(math.pi * (t - t0) / 0.25)
        return 0.0

    steps = loop.run(ref, 10.0, lambda t, _: ref, push, stop=caught, ou=ou, rng=rng)
    return steps, 0.5


def channels(f_lat, f_vert, cop_rel):
    """TYPE 2 channels (N, N mm) of a reaction applied at lateral offset cop_rel (m) from the plate
    centre: plate x = lateral, y = -AP, z = down; M_O = p x F - F x r, r = (0, 0, -DEPTH)."""
    f = np.array([f_lat, 0.0, -f_vert])
    p = np.array([cop_rel, 0.0, 0.0])
    r = np.array([0.0, 0.0, -DEPTH])
    mo = np.cross(p, f) - np.cross(f, r)
    return np.concatenate([f, 1000.0 * mo])


def write_c3d(path, steps, s, valid_s, ladder_side, lat_noise, rng, external_measured):
    m = s["mass_kg"]
    z = G / s["omega"] ** 2
    every = int(round(1.0 / (ANALOG_HZ * H)))
    st = steps[::every]
    n_a = len(st) // 5 * 5
    st = st[:n_a]
    plates = [PLATES[0], PLATES[1], math.copysign(PLATES[2], ladder_side)]
    an = np.zeros((18, n_a))
    for i, (t, x, v, zmp, acc, force) in enumerate(st):
        fz = m * G
        f_lat = m * acc  # the feet's force on the subject: w^2 (x - xZ) + disturbance
        p1, p2 = FEET
        w1 = min(max((p2 - zmp) / (p2 - p1), 0.0), 1.0)
        c1 = zmp if zmp <= p1 else p1
        c2 = zmp if zmp >= p2 else p2
        an[0:6, i] = channels(w1 * f_lat, w1 * fz, c1 - plates[0])
        an[6:12, i] = channels((1 - w1) * f_lat, (1 - w1) * fz, c2 - plates[1])
        an[12:18, i] = channels(force if external_measured else 0.0, LADDER_N, 0.0)
    noise_n = 2.0 * lat_noise
    for k in range(18):
        an[k] += rng.normal(0, noise_n if k % 6 < 3 else 1000.0 * 0.05 * noise_n, n_a)
    pts = np.zeros((4, 1, n_a // 5))
    frames = st[::5]
    pts[0, 0] = 1000.0 * (frames[:, 1] + rng.normal(0, 0.001 * lat_noise, len(frames)))
    pts[1, 0] = 1000.0 * rng.normal(0, 0.001 * lat_noise, len(frames))
    pts[2, 0] = 1000.0 * (z + rng.normal(0, 0.001 * lat_noise, len(frames)))
    pts[3, 0] = 1.0
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [POINT_HZ]
    c["parameters"]["POINT"]["LABELS"]["value"] = ["CentreOfMass"]
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    c["parameters"]["ANALOG"]["RATE"]["value"] = [ANALOG_HZ]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = [f"{a}{k}" for k in (1, 2, 3)
                                                    for a in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")]
    c["parameters"]["ANALOG"]["UNITS"]["value"] = ["N", "N", "N", "Nmm", "Nmm", "Nmm"] * 3
    c["parameters"]["ANALOG"]["SCALE"]["value"] = [1.0] * 18
    c["parameters"]["ANALOG"]["OFFSET"]["value"] = [0] * 18
    c["parameters"]["ANALOG"]["GEN_SCALE"]["value"] = [1.0]
    c["data"]["points"] = pts
    c["data"]["analogs"] = an[np.newaxis, :, :]
    c.add_parameter("FORCE_PLATFORM", "USED", [3])
    c.add_parameter("FORCE_PLATFORM", "TYPE", [2, 2, 2])
    c.add_parameter("FORCE_PLATFORM", "ZERO", [0, 0])
    c.add_parameter("FORCE_PLATFORM", "CHANNEL",
                    [[1, 7, 13], [2, 8, 14], [3, 9, 15], [4, 10, 16], [5, 11, 17], [6, 12, 18]])
    corners = np.zeros((3, 4, 3))
    for k, cx in enumerate(plates):
        a, b = HALF
        # Corners in the C3D order, plate frame (+x+y, -x+y, -x-y, +x-y), in mm.
        corners[0, :, k] = 1000.0 * np.array([cx + a, cx - a, cx - a, cx + a])
        corners[1, :, k] = 1000.0 * np.array([-b, -b, b, b])
    c.add_parameter("FORCE_PLATFORM", "CORNERS", corners)
    c.add_parameter("FORCE_PLATFORM", "ORIGIN", np.tile([[0.0], [0.0], [-1000.0 * DEPTH]], (1, 3)))
    c.add_parameter("EVENT", "USED", [1])
    c.add_parameter("EVENT", "LABELS", ["Valid start"])
    c.add_parameter("EVENT", "CONTEXTS", ["General"])
    c.add_parameter("EVENT", "TIMES", np.array([[0.0], [valid_s]]))
    c.write(str(path))


def generate(a):
    rng = np.random.default_rng(a.seed)
    s = subject(rng)
    loop = Loop(s, a.delay_s, a.lag_s)
    out = Path(a.out)
    (out / "trials").mkdir(parents=True, exist_ok=True)
    motions = {"paper": ["a", "c", "d", "e"], "push": ["push"], "full": ["a", "c", "d", "e", "push"]}[a.protocol]
    manifest = [
        "# Written by scripts/independent_session.py (not by comzmp).", "",
        "[subject]", f"mass_kg = {s['mass_kg']}", "height_m = 1.75", "",
        "[lab]", 'lateral_axis = "x"', 'vertical_axis = "z"', "",
        "[com]", 'source = "point"', 'point = "CentreOfMass"', "",
        "[plates]", "feet = [1, 2]", "assist = 3", "",
        "[filter]", "order = 2", "cutoff_hz = 2.0", "",
    ]
    k = 0
    for motion in motions:
        for j in range(a.trials_per_type):
            side = 1.0 if j % 2 == 0 else -1.0
            ref = rng.normal(0.0, a.reference_sd) if a.reference_sd > 0 else 0.0
            steps, valid = trial(loop, motion, side, ref, rng, (a.ou_sd, 0.5))
            name = f"trials/{motion}_{'left' if side > 0 else 'right'}_{j + 1:02d}.c3d"
            write_c3d(out / name, steps, s, valid, side, a.noise, rng, motion in ("d", "e"))
            manifest += ["[[trial]]", f'file = "{name}"', f'motion = "{motion}"',
                         'condition = "controlled-height"', ""]
            k += 1
    (out / "session.toml").write_text("\n".join(manifest))
    truth = dict(s, reference_m=0.0, com_height_m=G / s["omega"] ** 2,
                 effects=dict(delay_s=a.delay_s, lag_s=a.lag_s, ou_sd_m_s2=a.ou_sd,
                              reference_sd_m=a.reference_sd, height_kappa_per_m=0.0, ou_tau_s=0.5))
    (out / "truth.json").write_text(json.dumps({"conditions": {"controlled-height": truth}}, indent=2))
    print(f"{k} trials in {out} (subject k1 {s['k1']:.3f}, k2 {s['k2']:.3f}, omega {s['omega']:.3f})")


TOL = {"omega": (0.01, True), "zmp_min_m": (0.003, False), "zmp_max_m": (0.003, False),
       "k1": (0.03, True), "k2": (0.03, True), "reference_m": (0.003, False), "delay_s": (0.02, False)}


def check(out, results):
    truth = json.loads((Path(out) / "truth.json").read_text())["conditions"]
    got = json.loads(Path(results).read_text())["conditions"]
    wrong = 0
    for label, c in got.items():
        t = truth[label]
        for key, (tol, rel) in TOL.items():
            tv = t["effects"]["delay_s"] + t["effects"]["lag_s"] if key == "delay_s" else t[key]
            v, ci, status = c[key]["value"], c[key]["ci95"], c[key]["status"]
            err = (v - tv) / abs(tv) if rel else v - tv
            covered = ci is not None and ci[0] <= tv <= ci[1]
            cw = status == "identified" and not covered
            wrong += cw
            print(f"{label} {key:<12} {v:9.4f} truth {tv:9.4f} err {err:+.4f} "
                  f"{'accurate' if abs(err) <= tol else 'off':<8} {status:<18}"
                  f"{' CONFIDENT-WRONG' if cw else ''}")
    print(f"confident-wrong: {wrong}")
    sys.exit(1 if wrong else 0)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "check":
        check(sys.argv[2], sys.argv[3])
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("out")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--protocol", choices=["paper", "push", "full"], default="paper")
    p.add_argument("--trials-per-type", type=int, default=8)
    p.add_argument("--delay-s", type=float, default=0.0)
    p.add_argument("--lag-s", type=float, default=0.0)
    p.add_argument("--ou-sd", type=float, default=0.0)
    p.add_argument("--reference-sd", type=float, default=0.0)
    p.add_argument("--noise", type=float, default=1.0, help="sensor noise as a multiple of 1 mm / 2 N")
    generate(p.parse_args())
