"""Parameters of the 9-joint Endo AM arm (seed paper Sec. II-A, Tables I and II).

The paper gives the structure of the chain (the D-H tables) but no numbers. Every number
below is a choice, with its reasoning in the docstring; docs/arm-kinematics-and-path.md
repeats them. SI units: m, rad, kg, s.

Joint vector q (length 9, chain order):
    q = [theta1, theta2, theta3, theta4, theta5, d6, theta7, theta8, theta9]
          rad     rad     rad     rad     rad    m    rad     rad     rad
theta8 is the physical wrist pitch (0 = straight wrist); its D-H angle is theta8 - 90 deg
(Table I). d6 is measured from the frame-5 origin along the instrument shaft (plain D-H,
no offset); the RCM lies ``rcm_distance`` along the shaft from that origin.

Base frame 0: z0 is the theta1 axis and points up (gravity = -9.81 z0); x0, y0 horizontal.
The dome's outward normal at its apex is +x0, so the stand-off error is measured along x0
and the path is drawn in the y0-z0 plane, as in the paper's Fig. 5.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np

from units.fmu_parameters import replace_from_ports

#: joint names in chain order (FMI names of the arm outputs)
JOINT_NAMES: Tuple[str, ...] = ("theta1", "theta2", "theta3", "theta4", "theta5", "d6",
                                "theta7", "theta8", "theta9")
#: joint types in chain order: "R" revolute, "P" prismatic
JOINT_TYPES: Tuple[str, ...] = ("R", "R", "R", "R", "R", "P", "R", "R", "R")
N_JOINTS = 9
N_EXTRACORPOREAL = 6  # theta1..d6


@dataclass(frozen=True)
class ArmGeometry:
    """Kinematic parameters of the Endo AM arm (modified / Craig D-H, Tables I and II).

    Extracorporeal chain (Table II), da Vinci Xi-like, every link > 250 mm (paper):
      a1 [m] 0.30: horizontal offset of the theta2 axis from the vertical theta1 axis
         (the Xi's boom-to-arm offset is of this order).
      a2, a3, a4 [m] 0.30 each: the three links of the planar chain theta2..theta5 (axes
         parallel and horizontal). Xi arm segments are 300-450 mm long; 0.30 m keeps the
         links above the paper's 250 mm and the two-link (a2, a4) problem well
         conditioned over the +-48 deg of shaft elevation the path needs (and more).
    Intracorporeal chain (Table I):
      d7 [m] 0.45: instrument shaft from its carriage (frame 6 origin) to the wrist pitch
         axis; with the wrist and nozzle the instrument is ~0.5 m long (paper: ~500 mm,
         Table III: nozzle 1 is 500 mm).
      a8 [m] 0.009: wrist pitch-to-yaw axis distance, the order of an 8 mm EndoWrist.
      nozzle_length [m] 0.017: frame 9 origin to the nozzle tip along the nozzle axis
         (x9): nozzle 2 is 15 mm long (Table III) plus a 2 mm mount at the yaw joint.
    RCM and the artificial constraints (see units/arm_kinematics.py):
      rcm_height [m] -0.26: the RCM lies on the theta1 axis, 0.26 m below the base origin
         (base hung from an overhead boom, as the Xi's). On the theta1 axis the RCM stays
         fixed for every theta1, and theta1 realises the virtual joint gamma directly.
      rcm_distance [m] 0.47: frame-5 origin (instrument holder) to the RCM along the
         shaft, held constant (constraint 1: the cannula is clamped to the holder, as on
         the Xi). It exceeds d7 a little so that d6 >= 0 reaches every wrist depth the
         path needs (wrist depth beyond the RCM = d6 + d7 - rcm_distance).
      link3_angle [rad] 2 pi / 3: theta2 + theta3, held constant (constraint 2: link 3
         translates without rotating, like the coupler of a parallelogram). With the RCM
         on the theta1 axis one RCM condition holds identically, so the planar chain
         needs these two extra conditions to be determined. 120 deg puts the start of
         link 4 (a1 + a3 cos(120 deg), -a3 sin(120 deg)) = (0.15, -0.26) m in frame-1
         plane coordinates, 0.15 m behind the RCM, so the holder's circle of radius
         rcm_distance about the RCM stays 0.32..0.39 m from it over the path (0.46 m at
         +-75 deg of shaft elevation): well inside the a2 + a4 = 0.60 m reach.
      elbow [1] +1: branch of the two-link (a2, a4) solution that keeps link 2 above
         the base and every link on the outer side of the body wall.
    Joint limits [rad, m]: lower and upper per joint in chain order. Revolute joints
      are reported inside the 2 pi window centred on their range, so a range may cross
      +-pi (theta3 does). Extracorporeal ranges cover the path with a margin, like
      mechanical stops; theta7 (roll) +-4.5 rad (Xi instrument roll ~ +-260 deg);
      theta8, theta9 +-1.75 rad (~100 deg, a little beyond the EndoWrist's ~90 deg
      because the paper's placement needs ~1.3 rad of pitch at the path centre and
      more at the far edge); d6 in [0, 0.30] m (insertion stroke).
    gravity [m/s^2]: gravitational acceleration in base coordinates (z0 up).
    """

    a1: float = 0.30
    a2: float = 0.30
    a3: float = 0.30
    a4: float = 0.30
    d7: float = 0.45
    a8: float = 0.009
    nozzle_length: float = 0.017
    rcm_height: float = -0.26
    rcm_distance: float = 0.47
    link3_angle: float = 2.0 * math.pi / 3.0
    elbow: int = 1
    joint_lower: Tuple[float, ...] = (-1.0, -2.8, 0.9, -3.0, -3.6, 0.0, -4.5, -1.75, -1.75)
    joint_upper: Tuple[float, ...] = (2.6, 1.0, 5.0, 0.6, -1.3, 0.30, 4.5, 1.75, 1.75)
    gravity: Tuple[float, float, float] = (0.0, 0.0, -9.81)

    def __post_init__(self):
        for name in ("a1", "a2", "a3", "a4", "d7", "a8", "nozzle_length", "rcm_distance"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"ArmGeometry.{name} must be > 0 m, got {getattr(self, name)!r}")
        if self.elbow not in (1, -1):
            raise ValueError(f"ArmGeometry.elbow must be +1 or -1, got {self.elbow!r}")
        if len(self.joint_lower) != N_JOINTS or len(self.joint_upper) != N_JOINTS:
            raise ValueError("ArmGeometry.joint_lower/joint_upper need 9 entries [rad, m]")
        for i, (lo, hi) in enumerate(zip(self.joint_lower, self.joint_upper)):
            if not lo < hi:
                raise ValueError(f"ArmGeometry joint limit of {JOINT_NAMES[i]}: lower {lo} >= upper {hi}")

    @property
    def rcm_position(self) -> np.ndarray:
        """RCM position in the base frame [m] (on the theta1 axis z0)."""
        return np.array([0.0, 0.0, self.rcm_height])


ARM_GEOMETRY = ArmGeometry()


# -- dynamics (documented in docs/arm-dynamics.md) ---------------------------------------
@dataclass(frozen=True)
class ArmDynamicsParameters:
    """Dynamics numbers the paper does not give (Sec. II-A gives only the ranges quoted).

    Order of every 6-tuple: theta1..theta5 (revolute, SI N m, rad) then d6 (prismatic, N, m).

    link_mass [kg]: links 1..6, inside the paper's 3-5 kg for the extracorporeal links,
        decreasing outwards as in a serial arm whose proximal links carry the distal drives.
        A 1200 mm^2 steel-equivalent section (7850 kg/m^3) of 300-500 mm gives 2.8-4.7 kg,
        so these masses and the section are mutually consistent.
    section_side [m]: side of the square link section, sqrt(1200 mm^2) = 34.6 mm (paper).
        Links are uniform bars along their D-H segment (units.arm_dynamics.link_inertials).
    wrist_mass [kg]: the whole intracorporeal subsystem, 200 g (paper), carried by link 6.
    wrist_diameter [m]: 8 mm, the instrument's diameter (paper, Sec. I).
    gear_ratio [1 | rad/m]: harmonic drives 100:1 on theta1..theta5 (typical of 6-9 kg
        class surgical/cobot joints); d6 a ball screw of 4 mm lead, G = 2 pi / 4 mm.
    rotor_inertia [kg m^2]: 1e-5, a 40-50 mm brushless motor plus the wave generator;
        G^2 I_rot = 0.1 kg m^2 on theta1..theta5 and 24.7 kg apparent mass on d6.
    coulomb_friction [N m | N]: 1.5 N m (about 2 % of the 75 N m limit, harmonic-drive
        no-load running torque at the output) and 4 N on the screw.
    viscous_friction [N m s/rad | N s/m]: 1.0 and 10.0.
    friction_velocity [rad/s | m/s]: velocity scale v_s of tanh(q'/v_s) smoothing the
        Coulomb sign (76 % of F_c at v_s): 0.02 rad/s and 2 mm/s, small against the
        joint speeds of the raster yet keeping the friction slope F_c/v_s within a 1 ms
        RK4 step (see auto_substeps).
    effort_limit [N m | N]: 75 N m (paper) and 150 N for the insertion axis.
    (Gravity is ArmGeometry.gravity, in the base frame.)
    spring_K [N m/rad]: wrist cable stiffness K7 = K8 = K9, case I/III 0.249 (Table IV;
        0.003 for cases II/IV).
    ctrl_omega [rad/s], ctrl_zeta [1]: computed-torque bandwidth 40 rad/s (6.4 Hz),
        critically damped; well below the 1 kHz control rate it stands for.
    wrist_inertia [kg m^2], wrist_damping [N m s/rad]: the optional dynamic wrist; 0 = off
        (the paper's massless spring). Suggested when on: 2e-6 kg m^2 (20 g at 10 mm) and
        1e-3 N m s/rad (damping ratio 0.7 at K = 0.249).
    """

    link_mass: tuple = (4.5, 4.0, 3.5, 3.5, 3.0, 3.0)
    section_side: float = float(np.sqrt(1200e-6))
    wrist_mass: float = 0.2
    wrist_diameter: float = 8e-3
    gear_ratio: tuple = (100.0, 100.0, 100.0, 100.0, 100.0, 2.0 * float(np.pi) / 4e-3)
    rotor_inertia: tuple = (1e-5,) * 6
    coulomb_friction: tuple = (1.5, 1.5, 1.5, 1.5, 1.5, 4.0)
    viscous_friction: tuple = (1.0, 1.0, 1.0, 1.0, 1.0, 10.0)
    friction_velocity: tuple = (0.02, 0.02, 0.02, 0.02, 0.02, 2e-3)
    effort_limit: tuple = (75.0, 75.0, 75.0, 75.0, 75.0, 150.0)
    spring_K: float = 0.249
    ctrl_omega: float = 40.0
    ctrl_zeta: float = 1.0
    wrist_inertia: float = 0.0
    wrist_damping: float = 0.0

    def __post_init__(self):
        for name in ("link_mass", "gear_ratio", "rotor_inertia", "coulomb_friction",
                     "viscous_friction", "friction_velocity", "effort_limit"):
            value = getattr(self, name)
            if len(value) != 6:
                raise ValueError(f"ArmDynamicsParameters.{name} needs 6 values (theta1..d6), got {len(value)}")
        for name in ("link_mass", "gear_ratio", "friction_velocity", "effort_limit"):
            if min(getattr(self, name)) <= 0.0:
                raise ValueError(f"ArmDynamicsParameters.{name} must be > 0 (SI units), got {getattr(self, name)}")
        for name in ("rotor_inertia", "coulomb_friction", "viscous_friction"):
            if min(getattr(self, name)) < 0.0:
                raise ValueError(f"ArmDynamicsParameters.{name} must be >= 0 (SI units), got {getattr(self, name)}")
        if not self.spring_K > 0.0:
            raise ValueError(f"ArmDynamicsParameters.spring_K {self.spring_K} N m/rad must be > 0")
        if not (self.ctrl_omega > 0.0 and self.ctrl_zeta > 0.0):
            raise ValueError(f"ArmDynamicsParameters.ctrl_omega {self.ctrl_omega} rad/s and ctrl_zeta "
                             f"{self.ctrl_zeta} must be > 0")
        if self.wrist_inertia < 0.0 or self.wrist_damping < 0.0 or self.wrist_mass <= 0.0:
            raise ValueError("ArmDynamicsParameters.wrist_mass [kg] must be > 0, wrist_inertia [kg m^2] and "
                             "wrist_damping [N m s/rad] >= 0")


ARM_DYNAMICS = ArmDynamicsParameters()
#: ArmDynamicsParameters field -> FMU parameter port of the arm
PARAMETER_PORTS = {"spring_K": "K", "ctrl_omega": "ctrl_omega", "ctrl_zeta": "ctrl_zeta",
                   "wrist_inertia": "wrist_inertia", "wrist_damping": "wrist_damping"}
#: ports of the per-joint wrist spring constants; 0 means "use K"
STIFFNESS_PORTS = ("K7", "K8", "K9")


def dynamics_from_ports(values, base: ArmDynamicsParameters = ARM_DYNAMICS) -> ArmDynamicsParameters:
    """The arm's dynamics parameters from FMU parameter values by port name."""
    return replace_from_ports(base, values, PARAMETER_PORTS)


def wrist_stiffness(values, spring_K: float) -> Tuple[float, float, float]:
    """K7, K8, K9 [N m/rad] from the ports (0 or absent: the common spring_K)."""
    return tuple(float(values.get(port) or spring_K) for port in STIFFNESS_PORTS)
