"""Evidence for two departures from the paper's text (docs/paper-notes.md).

Under the law, the last trailer's velocity equals its command (a test checks it at
every sample), so its pose follows a unicycle driven by eq. (16). This script drives
that unicycle with the law read literally and with the fixes, and prints what each does.

Run: python examples/paper_errata.py
"""

import math

from ntrailer import Gains, simulate, wrap_angle
from ntrailer.engine.simulate import rk4_step

PAPER_GAINS = Gains()


def law(x, y, th, literal_sign=False, wrap=True, g=PAPER_GAINS):
    s = (1.0 if x >= 0 else 0.0) if literal_sign else (1.0 if x >= 0 else -1.0)
    u = g.alpha_u * s * ((y * y - x * x) * math.cos(th) - 2 * x * y * math.sin(th))
    e = math.atan2(2 * x * y, x * x - y * y) - th
    return g.alpha_w * (wrap_angle(e) if wrap else e), u


def unicycle(q0, duration=20.0, dt=1e-3, **kw):
    q = list(q0)
    turned = 0.0
    for k in range(round(duration / dt)):
        w, u = law(*q, **kw)

        def f(t, z, w=w, u=u):
            return [u * math.cos(z[2]), u * math.sin(z[2]), w]

        q_next = rk4_step(f, k * dt, q, dt)
        turned += abs(q_next[2] - q[2])
        q = q_next
    return q, turned


if __name__ == "__main__":
    print("1. sign of eq. (14): sgn(x) = 0 for x < 0 (literal) against +-1")
    for start in [(-1.0, 1.0, 0.0), (-1.5, -0.5, 0.5)]:
        lit, _ = unicycle(start, literal_sign=True)
        fix, _ = unicycle(start)
        print(
            f"   start {start}: literal ends {math.hypot(*lit[:2]):.3f} m from the goal, "
            f"fixed {math.hypot(*fix[:2]):.4f} m"
        )
    print("2. heading error not wrapped against wrapped to (-pi, pi]")
    for start in [(1.0, 0.5, 2 * math.pi + 0.3), (0.8, -0.6, 3.0)]:
        raw, turned_raw = unicycle(start, wrap=False)
        fix, turned_fix = unicycle(start)
        print(
            f"   start theta = {start[2]:.2f}: unwrapped turns {turned_raw:.2f} rad in all, "
            f"ends at heading error {wrap_angle(raw[2]):+.3f}; wrapped turns "
            f"{turned_fix:.2f} rad, ends at {wrap_angle(fix[2]):+.3f}"
        )
    print("3. the full vehicle (n = 3) from the same starts with the fixes, 20 s:")
    for start in [(-1.0, 1.0), (-1.5, -0.5)]:
        r = simulate(initial=(*start, 0, 0, 0, 0))
        s = r.summary
        print(
            f"   {start}: final error {s['final_position_error']:.4f} m, "
            f"max |beta| {s['max_joint_angle']:.2f} rad"
        )
