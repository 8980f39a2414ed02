"""Kane, Ryan & Banerjee (1987) spin-up in Exudyn: a geometrically exact planar beam.

The beam of scenes/spinup.toml (L = 10 m, rho = 1.2 kg/m, EA = 2.8e7 N, EI = 1.4e4 N m^2,
no payload) is clamped at the origin to a hub whose angle follows the prescribed profile
theta(t); gravity is off. Two element families, both geometrically exact in the planar
sense (finite rotations, exact axial strain), integrated by Exudyn's generalized-alpha:

- ObjectBeamGeometricallyExact2D (Simo-Reissner, linear interpolation of x, y, phi):
  node 0 is held at (0, 0) and its rotation phi_0 = theta(t);
- ObjectANCFCable2D (Euler-Bernoulli, cubic Hermite in position and slope vector):
  node 0 is held at (0, 0) and its slope vector at (cos theta, sin theta).

The output is the tip deflection in the rotating frame, v_tip = -sin(theta) X + cos(theta) Y,
sampled every 0.01 s: the r2 component of the tip's position, the project's v(L).
"""

import math
import time

import numpy as np

import exudyn as exu
from exudyn.advancedUtilities import CreateSymbolicUserFunction
from exudyn.itemInterface import (
    CoordinateConstraint,
    MarkerNodeCoordinate,
    NodePoint2DSlope1,
    NodePointGround,
    NodeRigidBody2D,
    ObjectANCFCable2D,
    ObjectBeamGeometricallyExact2D,
    SensorNode,
)

# The arm of scenes/spinup.toml (parameters by the spec's names).
L = 10.0
RHO = 1.2
E = 7.0e10
A = 4.0e-4
IZ = 2.0e-7
EA = E * A
EI = E * IZ
# Only the Reissner element needs these (the Euler-Bernoulli models neglect both):
# the section's rotary inertia rho*Iz/A, and a shear stiffness kappa G A with nu = 0.3.
ROTARY = RHO * IZ / A
GA = 5.0 / 6.0 * E / (2.0 * 1.3) * A
TS = 15.0
DURATION = 30.0
SAMPLE = 0.01
VERBOSE = 0
MODIFIED_NEWTON = False
NEWTON_RTOL = 1e-8
NEWTON_ATOL = 1e-4


def theta(t, omega, ts=TS):
    """The scene's `spinup` profile (model-runtime's `kind = "spinup"`)."""
    if t < ts:
        return omega / ts * (t * t / 2.0 + (ts / (2.0 * math.pi)) ** 2 * (math.cos(2.0 * math.pi * t / ts) - 1.0))
    return omega * (t - ts / 2.0)


def _symbolic_offset(mbs, omega, part):
    """The hub profile as an Exudyn symbolic user function, evaluated in C++ (a Python
    callback per Newton iteration would dominate the cost); `part` picks theta, cos or sin."""
    esym = exu.symbolic

    def offset(mbs, t, itemNumber, lOffset):
        ramp = omega / TS * (t * t / 2.0 + (TS / (2.0 * math.pi)) ** 2 * (esym.cos(2.0 * math.pi * t / TS) - 1.0))
        th = esym.IfThenElse(t < TS, ramp, omega * (t - TS / 2.0))
        # Coordinates are displacements from the reference configuration (slope (1, 0)).
        return {"theta": th, "cos": esym.cos(th) - 1.0, "sin": esym.sin(th)}[part]

    return CreateSymbolicUserFunction(mbs, offset, "offsetUserFunction", itemTypeName="ObjectConnectorCoordinate")


def _clamp(mbs, root, prescribed, omega, keep):
    """Hold the root's coordinates 0, 1 at the origin and each (coordinate, part) of
    `prescribed` at that function of theta(t)."""
    ground = mbs.AddNode(NodePointGround())
    m_ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    for c in (0, 1):
        m = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=root, coordinate=c))
        mbs.AddObject(CoordinateConstraint(markerNumbers=[m_ground, m]))
    for c, part in prescribed:
        m = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=root, coordinate=c))
        f = _symbolic_offset(mbs, omega, part)
        keep.append(f)
        mbs.AddObject(CoordinateConstraint(markerNumbers=[m_ground, m], offsetUserFunction=f))


def _beam2d(mbs, n, omega, keep):
    h = L / n
    nodes = [mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[i * h, 0.0, 0.0])) for i in range(n + 1)]
    for i in range(n):
        mbs.AddObject(
            ObjectBeamGeometricallyExact2D(
                nodeNumbers=[nodes[i], nodes[i + 1]],
                length=h,
                massPerLength=RHO,
                crossSectionInertia=ROTARY,
                bendingStiffness=EI,
                axialStiffness=EA,
                shearStiffness=GA,
            )
        )
    # phi_0 = theta(t): the section at the root turns with the hub.
    _clamp(mbs, nodes[0], [(2, "theta")], omega, keep)
    return nodes[-1], 3 * (n + 1)


def _ancf(mbs, n, omega, keep):
    h = L / n
    nodes = [mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[i * h, 0.0, 1.0, 0.0])) for i in range(n + 1)]
    for i in range(n):
        mbs.AddObject(
            ObjectANCFCable2D(
                nodeNumbers=[nodes[i], nodes[i + 1]],
                length=h,
                massPerLength=RHO,
                bendingStiffness=EI,
                axialStiffness=EA,
            )
        )
    # The root's slope vector r'(0) = (cos theta, sin theta): along r1, and of unit length,
    # so the axial strain at x = 0 is held at 0 instead of rho Omega^2 L^2 / (2 EA) = 2e-4
    # (a boundary layer one element wide, which refinement removes; it does not bend the beam).
    # A constraint on the direction alone needs a Python vector user function, 5x slower.
    _clamp(mbs, nodes[0], [(2, "cos"), (3, "sin")], omega, keep)
    return nodes[-1], 4 * (n + 1)


def solve(mbs, duration, steps, rho_inf, sample, rtol, atol, modified_newton=False):
    """Exudyn's generalized-alpha over `duration` in `steps` fixed steps (full Newton
    unless `modified_newton`), sensors every `sample`; no files written. True if it ran
    to the end."""
    s = exu.SimulationSettings()
    s.timeIntegration.endTime = duration
    s.timeIntegration.numberOfSteps = steps
    s.timeIntegration.generalizedAlpha.spectralRadius = rho_inf
    s.timeIntegration.verboseMode = VERBOSE
    s.timeIntegration.adaptiveStep = False
    s.timeIntegration.newton.useModifiedNewton = modified_newton
    s.timeIntegration.newton.relativeTolerance = rtol
    s.timeIntegration.newton.absoluteTolerance = atol
    s.solutionSettings.writeSolutionToFile = False
    s.solutionSettings.sensorsWritePeriod = sample
    s.displayComputationTime = False
    s.displayStatistics = False
    return exu.SolveDynamic(mbs, s, solverType=exu.DynamicSolverType.GeneralizedAlpha, showHints=True)


def run(element, n, steps, omega, rho_inf=0.9, duration=DURATION):
    """One spin-up: returns ((wall, CPU) seconds of the solve, setup seconds, dofs, t, v_tip)."""
    t0 = time.perf_counter()
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    build = {"beam2d": _beam2d, "ancf": _ancf}[element]
    keep = []  # the symbolic functions' expression trees must outlive the solve
    tip, dofs = build(mbs, n, omega, keep)
    sensor = mbs.AddSensor(
        SensorNode(
            nodeNumber=tip,
            outputVariableType=exu.OutputVariableType.Position,
            storeInternal=True,
            writeToFile=False,
        )
    )
    mbs.Assemble()
    t1 = time.perf_counter()
    c1 = time.process_time()
    ok = solve(mbs, duration, steps, rho_inf, SAMPLE, NEWTON_RTOL, NEWTON_ATOL, MODIFIED_NEWTON)
    t2 = time.perf_counter()
    c2 = time.process_time()
    if not ok:
        raise RuntimeError(f"Exudyn failed: {element} n={n} steps={steps} omega={omega}")
    data = mbs.GetSensorStoredData(sensor)
    t = data[:, 0]
    th = np.array([theta(ti, omega) for ti in t])
    v_tip = -np.sin(th) * data[:, 1] + np.cos(th) * data[:, 2]
    # Sensor samples land on steps: keep the ones on the 0.01 s grid.
    grid = np.round(t / SAMPLE)
    keep = np.abs(t - grid * SAMPLE) < 1e-9
    _, first = np.unique(grid[keep], return_index=True)
    t = t[keep][first]
    v_tip = v_tip[keep][first]
    return (t2 - t1, c2 - c1), t1 - t0, dofs, t, v_tip


if __name__ == "__main__":
    # `python exudyn_spinup.py ELEMENT N STEPS OMEGA DURATION`: one solve in a fresh
    # process, its (wall, CPU) seconds as JSON on the last line. peers.py times its
    # matched pairs this way: in the process that ran the ladder and built SymPy's models,
    # the ANCF solves took 1.1-1.6x their fresh-process CPU time (0.215 s against 0.133 s
    # for 4 elements at h = 10 ms, 4 rad/s), which a fresh `flexarm run` never pays.
    import json
    import sys

    element, n, steps, omega, duration = sys.argv[1:6]
    (wall, cpu), *_ = run(element, int(n), int(steps), float(omega), duration=float(duration))
    print(json.dumps([wall, cpu]))
