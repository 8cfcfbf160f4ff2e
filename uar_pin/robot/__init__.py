"""What the vehicle is: validated parameters (``params``), the URDF written from them (``urdf``),
URDF validation and the Pinocchio model on either root (``model``), rotor geometry and the wrench
and mixer matrices (Eq. 20), the arm loop's tuning scenario (``armtuning``) and the arm's poses in the
mission (``armposes``).

May import: ``uar_pin.core``, Pinocchio, NumPy.
"""

from ..core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "Robot": ".model", "load_robot": ".model", "on_root": ".model", "validate_urdf": ".model", "ModelError": ".model",
    "EULER_COORDINATES": ".model", "rotor_geometry": ".model", "RotorGeometry": ".model",
    "VehicleParams": ".params", "load_params": ".params", "default_params": ".params", "ParameterError": ".params",
    "urdf_text": ".urdf", "ArmTuning": ".armtuning", "ArmStep": ".armtuning",
    "ArmPoses": ".armposes",
})
