"""The paper's experiment in a page of API calls.

Runs the four controllers of the paper's Table I on the bundled 2-DOF arm and prints MATE/MAAE
over the last 10 s. ``rbfnn paper`` does the same with figures and saved results.

    python examples/paper_experiment.py --duration 2000
"""

import argparse

import numpy as np

import rbfnn
from rbfnn.nodes import kmeans_centers, sample_zd
from rbfnn.paper import PUBLISHED
from rbfnn.trajectories import paper_trajectory

parser = argparse.ArgumentParser()
parser.add_argument("--duration", type=float, default=200.0, help="simulated seconds")
args = parser.parse_args()

robot = rbfnn.robots.load("paper_2dof")  # Pinocchio model of robots/urdf/paper_2dof.urdf
traj = paper_trajectory()  # q_d = [sin t, cos t]
dt = 0.01  # the paper's control period
K1, K2 = [10.0, 6.0], [3.0, 1.8]  # the paper's gains

# RBFNN-O: 20 nodes where K-means puts them along Z_d = [q_d, q_d', q_d''] (6-D).
_, Z = sample_zd(traj, dt, ticks=6300)  # the first 6300 control ticks
centers = kmeans_centers(Z, 20, seed=0, n_init=100)
net = {"sigma": 1.1, "gamma": 6.0, "w0": 10.0}

controllers = {
    "PID": rbfnn.PID(K1, K2, KI=0.05),
    "MBFF": rbfnn.MBFF(K1, K2),
    "RBFNN-L": rbfnn.RBFNN(K1, K2, centers="lattice", lattice_levels=[-1, 0, 1], **net),
    "RBFNN-O": rbfnn.RBFNN(K1, K2, centers=centers, **net),
}
for name, ctrl in controllers.items():
    res = rbfnn.simulate(
        robot,
        ctrl,
        traj,
        args.duration,
        control_dt=dt,
        q0=np.zeros(2),
        v0=np.zeros(2),
        progress=name,
    )
    m = res.metrics(window=10.0)  # the last 10 s
    print(
        f"{name:8s} MATE = {np.round(m['MATE'], 7)} rad   MAAE = {np.round(m['MAAE'], 6)} N m"
        f"   (paper: MATE {PUBLISHED[name]['MATE']})"
    )
