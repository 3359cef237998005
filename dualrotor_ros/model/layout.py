"""Index layout shared by the compiled kernels and the Python side (MODEL-SPEC section 2).

State z = [q; dq/dt] with q = [x_I, y_I, thx_I, thy_I, x_II, y_II, thx_II, thy_II,
x_1, y_1, x_2, y_2, x_4, y_4]. Kept in one module so the kernel, the NumPy reference and the
statics/linearisation can never disagree about an index.
"""
import numpy as np

N_DOF = 14
N_STATE = 2 * N_DOF
DOF_NAMES = ('x_I', 'y_I', 'thx_I', 'thy_I', 'x_II', 'y_II', 'thx_II', 'thy_II',
             'x_1', 'y_1', 'x_2', 'y_2', 'x_4', 'y_4')
STATE_NAMES = DOF_NAMES + tuple('d' + n for n in DOF_NAMES)
ROTATIONAL_DOFS = (2, 3, 6, 7)

# Scalar parameter vector P.
(M_I, JD_I, JP_I, M_II, JD_II, JP_II, E_I, E_II, PHI_I, PHI_II,
 L1, L2, L3, L4, L5, M_P1, M_P2, M_P4, K_P1, K_P2, K_P4, A_P1, A_P2, A_P4,
 C_P1, C_P2, C_P4, GRAV) = range(28)
N_P = 28

# Bearing table B, one row per bearing (1, 2, 3, 4 -> rows 0..3).
(B_NB, B_CB, B_GAMMA, B_EXP, B_CAGE_I, B_CAGE_II, B_CAGE0, B_COS_STEP, B_SIN_STEP) = range(9)
N_B_COLS = 9
N_BEARINGS = 4
BEARING_NAMES = ('bearing_1', 'bearing_2', 'bearing_3', 'bearing_4')

# Angle accumulators, each kept wrapped to its own period so precision does not decay with time:
# psi_I, psi_II (unbalance angles), the four cage angles (period 2 pi / N_b),
# Phi_I, Phi_II mod 2 pi.
A_PSI_I, A_PSI_II, A_CAGE1, A_CAGE2, A_CAGE3, A_CAGE4, A_ROT_I, A_ROT_II = range(8)
N_ANGLES = 8
N_TRIG = 6   # angles whose sin/cos enter the right-hand side (psi and cage angles)

# Drive state per rotor: current speed (rad/s), target speed (rad/s), max |acceleration| (rad/s^2).
D_OMEGA, D_TARGET, D_ACCEL = range(3)

# Kernel status codes.
STATUS_OK = 0
STATUS_DIVERGED = 1


def dof_index(name):
    return DOF_NAMES.index(name)


def zeros_state():
    return np.zeros(N_STATE)
