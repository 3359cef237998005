"""Index layout shared by the compiled kernels and the Python side (docs/model.md §2).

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
# Faults (docs/faults.md): sense of rotation of rotor II (+1 / -1), support rest points,
# and three rub contacts of R_FIELDS values each.
DIR_II, OX_P1, OY_P1, OX_P2, OY_P2, OX_P4, OY_P4 = range(28, 35)
R_K, R_GAP, R_MU, R_C, R_RADIUS = range(5)     # offsets inside one rub block
R_FIELDS = 5
RUB_INNER, RUB_OUTER, RUB_SHAFTS = 35, 40, 45
RUB_NAMES = ('rub_inner', 'rub_outer', 'rub_shafts')
RUB_BASES = (RUB_INNER, RUB_OUTER, RUB_SHAFTS)
N_P = 50

# Bearing table B, one row per bearing (1, 2, 3, 4 -> rows 0..3). The defect columns describe
# one local defect per race: depth (m), half width (rad), pi / width, centre angle at t = 0.
(B_NB, B_CB, B_GAMMA, B_EXP, B_CAGE_I, B_CAGE_II, B_CAGE0, B_COS_STEP, B_SIN_STEP,
 B_SPACING, B_DEFECT, B_DI_DEPTH, B_DI_HALF, B_DI_K, B_DI_ANG0,
 B_DO_DEPTH, B_DO_HALF, B_DO_K, B_DO_ANG0) = range(19)
N_B_COLS = 19
N_BEARINGS = 4
BEARING_NAMES = ('bearing_1', 'bearing_2', 'bearing_3', 'bearing_4')

# Angle accumulators, each kept wrapped to its own period so precision does not decay with time:
# psi_I, psi_II (unbalance angles), the four cage angles (period 2 pi / N_b),
# Phi_I, Phi_II mod 2 pi.
A_PSI_I, A_PSI_II, A_CAGE1, A_CAGE2, A_CAGE3, A_CAGE4, A_ROT_I, A_ROT_II = range(8)
N_ANGLES = 8
N_TRIG = 6   # angles whose sin/cos enter the right-hand side (psi and cage angles)

# Accelerometers: absolute acceleration of each pedestal along X and Y (m/s^2).
ACCELEROMETER_NAMES = ('pedestal_1_x', 'pedestal_1_y', 'pedestal_2_x', 'pedestal_2_y',
                       'pedestal_4_x', 'pedestal_4_y')
ACCELEROMETER_DOFS = (8, 9, 10, 11, 12, 13)

# Drive state per rotor: current speed (rad/s), target speed (rad/s), max |acceleration| (rad/s^2).
D_OMEGA, D_TARGET, D_ACCEL = range(3)

# Kernel status codes.
STATUS_OK = 0
STATUS_DIVERGED = 1


def dof_index(name: str) -> int:
    return DOF_NAMES.index(name)


def zeros_state() -> np.ndarray:
    return np.zeros(N_STATE)
