"""uar-pin: from a URDF to a tuned, verified, deployable controller for an aerial manipulator.

The subpackages are the layers of the data flow, each importing only those
below it (``tests/test_layers.py`` holds them to it)::

    cli                      the ``uar`` command
    jobs                     what ``uar`` runs: mission, Monte-Carlo, benchmark
    tuning                   the Eq. 41 cost, the bee colony, CMA-ES, tuning runs
    export                   C kernels, the embedded controller library, MJCF
    scenario                 scenario files -> inputs -> metrics -> figures
    sim                      plant, compile cache, rollouts, the closed loop
    control                  observer, LADRC, PID, cascade, allocation, stability
    dynamics                 spatial algebra, the CasADi twin, the paper's kinematics and Lagrange
    robot                    parameters, URDF, loading, rotor geometry: what the vehicle is
    core                     errors, file validation, CasADi select helpers

The main names are re-exported here (imported on first use).
"""

from .core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "EULER_COORDINATES": ".robot.model",
    "ModelError": ".robot.model",
    "Robot": ".robot.model",
    "load_robot": ".robot.model",
    "rotor_geometry": ".robot.model",
    "validate_urdf": ".robot.model",
    "ParameterError": ".robot.params",
    "VehicleParams": ".robot.params",
    "default_params": ".robot.params",
    "load_params": ".robot.params",
    "UarError": ".core.errors",
    "dynamics_functions": ".dynamics.twin",
    "frame_functions": ".dynamics.twin",
    "lagrange_functions": ".dynamics.lagrange",
})
__version__ = "0.1.0"
