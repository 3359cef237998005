/* Index layout of the state, parameter vector and bearing table (docs/model.md section 2).
 * The same numbers as dualrotor_ros/model/layout.py; kernels.py compares the two when it
 * loads the library (dr_layout) and refuses to run if they differ. */
#ifndef DR_LAYOUT_H
#define DR_LAYOUT_H

enum {
    N_DOF = 14, N_STATE = 28, N_P = 50, N_B_COLS = 19, N_BEARINGS = 4, N_ANGLES = 8,
    N_TRIG = 6, N_ACCEL = 6
};

/* Scalar parameter vector P. */
enum {
    M_I, JD_I, JP_I, M_II, JD_II, JP_II, E_I, E_II, PHI_I, PHI_II,
    L1, L2, L3, L4, L5, M_P1, M_P2, M_P4, K_P1, K_P2, K_P4, A_P1, A_P2, A_P4,
    C_P1, C_P2, C_P4, GRAV,
    DIR_II, OX_P1, OY_P1, OX_P2, OY_P2, OX_P4, OY_P4
};
enum { R_K, R_GAP, R_MU, R_C, R_RADIUS };
enum { RUB_INNER = 35, RUB_OUTER = 40, RUB_SHAFTS = 45 };

/* Bearing table B, one row per bearing. */
enum {
    B_NB, B_CB, B_GAMMA, B_EXP, B_CAGE_I, B_CAGE_II, B_CAGE0, B_COS_STEP, B_SIN_STEP,
    B_SPACING, B_DEFECT, B_DI_DEPTH, B_DI_HALF, B_DI_K, B_DI_ANG0,
    B_DO_DEPTH, B_DO_HALF, B_DO_K, B_DO_ANG0
};

/* Angle accumulators and drive rows. */
enum { A_PSI_I, A_PSI_II, A_CAGE1, A_CAGE2, A_CAGE3, A_CAGE4, A_ROT_I, A_ROT_II };
enum { D_OMEGA, D_TARGET, D_ACCEL };
enum { STATUS_OK = 0, STATUS_DIVERGED = 1 };

#endif
