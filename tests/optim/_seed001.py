"""The seed-001-shaped MPC problem (building-blocks reference §3.3): 4 states, 3 inputs,
dt = 20 ms, Np = 10, Nc = 3, Q = diag(10, 1, 5, 20), R = 0.1 I, S_Δu = I,
|u| ≤ (0.35, 0.30, 0.40), |Δu| ≤ (0.02, 0.02, 0.03). The plant is a lightly damped
two-mode system chosen here (the reference does not print its A, B)."""

import numpy as np
import scipy.linalg

DT = 0.02
AC = np.array([[0.0, 1.0, 0.0, 0.0], [-4.0, -0.2, 0.5, 0.0], [0.0, 0.0, 0.0, 1.0], [0.3, 0.0, -9.0, -0.3]])
BC = np.array([[0.0, 0.0, 0.0], [2.0, 0.5, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 3.0]])


def plant():
    M = scipy.linalg.expm(np.block([[AC, BC], [np.zeros((3, 7))]]) * DT)
    return M[:4, :4], M[:4, 4:]


KW = dict(
    Np=10,
    Nc=3,
    Q=[10.0, 1.0, 5.0, 20.0],
    W=[0.1, 0.1, 0.1],
    S=[1.0, 1.0, 1.0],
    u_min=[-0.35, -0.30, -0.40],
    u_max=[0.35, 0.30, 0.40],
    du_min=[-0.02, -0.02, -0.03],
    du_max=[0.02, 0.02, 0.03],
)
