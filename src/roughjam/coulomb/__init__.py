"""The Coulomb-friction baseline: frictional disks relaxed by damped molecular dynamics.

Disks i, j (radii R_i, R_j, centres x_i, angles u_i, angular velocities omega_i) touch
when delta = R_i + R_j - r > 0, r = |x_j - x_i| (minimum image).  With n = (x_j - x_i)/r
and t = (-n_y, n_x), the contact carries

    normal:      f_n = k_n delta                        (k_n = 1: roughjam's harmonic repulsion)
    tangential:  f_t = -k_t xi,   d xi / dt = v_t,   |k_t xi| <= mu k_n delta   (Cundall-Strack)
    v_t = (v_j - v_i) . t - (R_i omega_i + R_j omega_j)   (slip of j on i at the contact point)

The force on j is f_n n + f_t t (minus that on i); the torques are tau_i = -R_i f_t and
tau_j = -R_j f_t.  xi is created at 0 when a contact forms, clipped to the Coulomb limit
(a contact at the clip is fully mobilised: it slides) and forgotten when the contact opens.
xi, f_n and f_t are symmetric under i <-> j.  mu = 0 clips xi to 0: harmonic disks exactly.

Masses m_i = pi R_i^2 (unit areal density), moments of inertia I_i = m_i R_i^2 / 2.
Energies: V_n = sum delta^2 / 2, V_t = sum k_t xi^2 / 2, K = sum (m v^2 + I omega^2) / 2.

Integrator (``md.md_loop``): velocity Verlet with viscous damping, the force -b v_i on the
translations and the torque -b_r R_i^2 omega_i on the rotations (the rim speed R_i omega_i
damped like a translation), the damping of the second half-kick taken implicitly:

    v(t + dt/2) = (1 - g dt/2) v(t) + (dt/2m) F(t)                  (g = b/m, 2 b_r/m)
    x(t + dt) = x(t) + dt v(t + dt/2);  xi += dt v_t(t + dt/2), clipped at x(t + dt)
                (v_t along t at x(t + dt/2), so that the energy balance is second order)
    v(t + dt) = [v(t + dt/2) + (dt/2m) F(t + dt)] / (1 + g dt/2).

Springs (below the clip) are conservative; damping and sliding only remove energy, so
E = V_n + V_t + K never rises (up to the integration error).

A relaxation (``CoulombWorkspace.minimise``) starts at rest and ends when the largest
kinetic energy of one disk is below ``ke_tol`` (1e-20, Xiong et al.) after at least
``min_md_steps`` steps (CONVERGED); early when E < floor (BELOW_FLOOR: the state it would
reach has V_n < floor); or at ``max_md_steps`` (MAX_ITER, a failure).

The pair list (``pairlist``; ``neighbours``: cell lists, the pair table's images and
R_i + R_j) is kept sorted by pair key; ``xi[k]`` belongs to its pair k.  A rebuild saves
the pairs with xi != 0 (sorted keys), builds and sorts the new list and merges: the state
survives rebuilds and box rescalings exactly.

The modules: ``params`` (CoulombModel, plain data and its checks), ``configuration``
(CoulombConfiguration), ``kernels`` (the compiled contact law), ``pairlist`` (the compiled
sorted pair list), ``md`` (the compiled integrator ``md_loop`` and its named state),
``workspace`` (CoulombWorkspace), ``relaxation`` (the protocol's ``engine``, DampedMD),
``analysis`` (contacts, evaluate, analyse, equilibrium_matrix) and ``state`` (the
tangential state in packing files).
"""
from .analysis import (CoulombContacts, CoulombEvaluation, analyse, contacts, equilibrium_matrix,
                       evaluate)
from .configuration import CoulombConfiguration
from .kernels import add_contact_forces, contact_forces, contact_table
from .md import Disks, MdConstants, MdState, SpringList, md_loop
from .params import CoulombModel
from .relaxation import DampedMD, engine
from .state import read_state, write_state
from .workspace import ENGINE, MESSAGES, CoulombWorkspace, RelaxResult

__all__ = ["CoulombContacts", "CoulombEvaluation", "analyse", "contacts", "equilibrium_matrix",
           "evaluate", "CoulombConfiguration", "add_contact_forces", "contact_forces",
           "contact_table", "Disks", "MdConstants", "MdState", "SpringList", "md_loop",
           "CoulombModel", "DampedMD", "engine", "read_state", "write_state", "ENGINE",
           "MESSAGES", "CoulombWorkspace", "RelaxResult"]
