"""RBFNN-O on an arm given by a URDF path, with default gains and widths.

    python examples/own_urdf.py path/to/arm.urdf --duration 60

Without a path it uses the bundled paper arm's URDF. The reference is a sinusoid on every joint;
K1, K2 and sigma come from the framework's defaults (see rbfnn.defaults).
"""

import argparse

import numpy as np

import rbfnn
from rbfnn.trajectories import Sinusoid

parser = argparse.ArgumentParser()
parser.add_argument("urdf", nargs="?", default=str(rbfnn.robots.PAPER_URDF))
parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds")
parser.add_argument("--dt", type=float, default=1e-3, help="control period, s")
args = parser.parse_args()

robot = rbfnn.Robot.from_urdf(args.urdf)
n = robot.nv
lo, hi = robot.angle_limits()
centre = np.where(np.isfinite(lo + hi), (lo + hi) / 2, 0.0)
span = np.where(np.isfinite(hi - lo), (hi - lo) / 2, np.pi)
traj = Sinusoid(
    amplitude=0.3 * np.minimum(span, 1.0), omega=1.0, phase=np.linspace(0, np.pi, n), offset=centre
)

ctrl = rbfnn.RBFNN(centers="kmeans", m=20)  # K1, K2, sigma: "auto"
res = rbfnn.simulate(robot, ctrl, traj, args.duration, control_dt=args.dt, progress=robot.name)
print(f"{robot.name}: nv = {n}, K2 = {np.round(ctrl.K2_, 3)}, sigma = {ctrl.sigma_:.3f}")
print("MATE over the last period (rad):", np.round(res.metrics(traj.period)["MATE"], 6))
