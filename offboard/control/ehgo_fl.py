"""EHGO-FL baseline [24]: the same EHGO (3)/(26) and translational law (12) as EHGO-RLS-DI,
with rotational feedback linearization through the nominal input Jacobian instead of RLS-DI:

    tau = B_d(Theta^_1)^-1 (f_r - F_Theta1(Theta^_s) - sigma^_Theta,s)

i.e. tau = -B_d^-1 a with a = F_Theta1 + sigma^_s - f_r, the root U* of the RLS-DI residual
(8). B_d^-1 = I Psi^-1 is evaluated in closed form (offboard.model.b_d_solve).
"""

from __future__ import annotations

from offboard.control.base import EhgoController
from offboard.model import b_d_solve


class EhgoFl(EhgoController):
    """EHGO-FL: no rotational state of its own (n_rot_state = 0)."""

    name = "ehgo-fl"
    n_rot_state = 0

    def _fl(self, a, ang):
        ixx, iyy, izz = self.inertia
        return b_d_solve(ang[0], ang[1], ixx, iyy, izz, -a[0], -a[1], -a[2])

    def _torque_discrete(self, a, B, ang, h):
        return self._fl(a, ang)

    def _torque_continuous(self, a, B, ang, rot):
        return self._fl(a, ang), []
