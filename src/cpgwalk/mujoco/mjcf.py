"""The configured walker as an MJCF model (MuJoCo's XML), written from the configuration.

Conventions (docs/howto/mujoco.md): cpgwalk's plane (x forward, y up) is MuJoCo's x–z plane.
Link 1 is the root body with a slide in x, a slide in z and a hinge (axis −y, so that a positive
angle is counter-clockwise as θ₁ is); the hips turn about −y as well (q = θ_hip − π, 0 = straight
down), the knees about +y (q = θ_knee, folding backward). Only the feet (small spheres whose
centre is the model's foot point) touch the ground.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from ..config import Config
from ..errors import ConfigError

FOOT_RADIUS = 0.002      # m: the foot spheres (the model's feet are points)
LINK1_RADIUS = 0.008     # m: Link 1's sphere as drawn; its inertia is Link 1's least (`link1_inertia`)
TINY_INERTIA = 1e-9      # kg m^2: MuJoCo needs positive inertias where the model has none (the rods' axes)
LARGE_FRICTION = 100.0   # stands for mu = inf (MuJoCo needs a finite coefficient)


@dataclass(frozen=True)
class Servo:
    """The servo actuators: a velocity actuator (gain kv, N m s/rad, control = the commanded joint
    speed, clipped to ±ω_max) and a position actuator (gain kp, N m/rad, control = the angle the
    servo's speed integration has reached, within the joint range), summed on each joint."""

    kp: float = 50.0
    kv: float = 1.0


DEFAULT_SERVO = Servo()


def _f(x: float) -> str:
    return repr(float(x))


def contact_solref(config: Config) -> tuple[float, float]:
    """MuJoCo's direct (negative) solref (−stiffness, −damping) for the configured vertical spring and
    damper: MuJoCo's constraint acceleration per metre and per m/s, so k_y and b_y divided by the
    mass the foot carries — the whole body's (a foot carrying the body in single stance)."""
    b, g = config.body, config.ground
    mass = b.m + 2 * (b.m1 + b.m2)
    return -g.k_y / mass, -g.b_y / mass


def link1_inertia(config: Config) -> float:
    """Link 1's moment of inertia about the hip in the MJCF model (kg m^2): body.link1_inertia, but at
    least that of a solid sphere of Link 1's mass and the drawn radius, 2/5 m r^2 (2.56e-6 for the
    paper's 0.1 kg). A point mass (the paper's Link 1) leaves one motion of MuJoCo's tree with almost
    no inertia — Link 1 turning while the legs keep their direction — and the hip servos' reaction
    torque then gives it an acceleration beyond MuJoCo's limit (1e10): MuJoCo warns and resets the
    state (docs/howto/mujoco.md, "Link 1's inertia")."""
    b = config.body
    return max(b.link1_inertia, 0.4 * b.m * LINK1_RADIUS ** 2, TINY_INERTIA)


GROUND_FROM, GROUND_TO = -20.0, 200.0  # m: the x a ground of ramps spans (a plane has no ends)
GROUND_THICKNESS = 0.05                # m: each straight piece of a ground of ramps is a box this thick


def check_exportable(config: Config) -> None:
    """The MJCF export covers a plane at terrain.slope and the kinks of terrain.ramp_x / ramp_slope (straight
    pieces); Fourier terms and steps are not exported. Either dynamics exports the same body: MuJoCo
    simulates the body itself (the `simplified` dynamics and its damping are the original's approximation
    of it)."""
    te = config.terrain
    if any(te.fourier_a) or any(te.fourier_b) or te.step_x:
        raise ConfigError("terrain with Fourier terms or steps cannot be exported to MuJoCo yet: only "
                          "terrain.slope and its ramps (terrain.ramp_x, ramp_slope)")


def ground_pieces(config: Config) -> list[tuple[float, float, float, float]]:
    """The ground's straight pieces (x_a, y_a, x_b, y_b) from GROUND_FROM to GROUND_TO m: a plane's one, or
    one a ramp, p(x) = x tan(slope) + sum_k (tan slope_k - tan slope_k-1) max(0, x - ramp_x_k) (docs/model.md
    §4, as `core.terrain` sums it)."""
    height = ground_function(config)
    xs = [GROUND_FROM, *config.terrain.ramp_x, GROUND_TO]
    return [(a, height(a), b, height(b)) for a, b in zip(xs, xs[1:], strict=False)]


def ground_height(config: Config, x: float) -> float:
    """p(x) (m) of a plane at terrain.slope with its ramps (`ground_pieces`)."""
    return ground_function(config)(x)


def ground_function(config: Config) -> Callable[[float], float]:
    """p(x) as a function of x alone, the slopes' gradients worked out once (the replay asks it every step)."""
    te = config.terrain
    gradients = [math.tan(math.radians(a)) for a in (te.slope, *te.ramp_slope)]
    kinks = [(at, after - before) for at, before, after in zip(te.ramp_x, gradients, gradients[1:], strict=False)]
    first = gradients[0]

    def height(x: float) -> float:
        y = x * first
        for at, change in kinks:
            y += change * max(0.0, x - at)
        return y
    return height


def _ground_geoms(config: Config, contact: str) -> str:
    """The ground's MJCF: a plane at terrain.slope, or with ramps a box under each straight piece, its top face
    the piece (the boxes' faces meet at each kink)."""
    te = config.terrain
    rgba = 'rgba="0.8 0.8 0.75 1" contype="0" conaffinity="1"'
    if not te.ramp_x:
        return f'<geom name="ground" type="plane" size="0 0 0.05" euler="0 {_f(-math.radians(te.slope))} 0" ' \
               f'{rgba}\n          {contact}/>'
    out = []
    for k, (xa, ya, xb, yb) in enumerate(ground_pieces(config)):
        angle = math.atan2(yb - ya, xb - xa)
        half = 0.5 * math.hypot(xb - xa, yb - ya)
        cx = 0.5 * (xa + xb) + GROUND_THICKNESS * math.sin(angle)  # the centre: under the face's middle
        cz = 0.5 * (ya + yb) - GROUND_THICKNESS * math.cos(angle)
        out.append(f'<geom name="ground{k}" type="box" size="{_f(half)} 0.5 {_f(GROUND_THICKNESS)}" '
                   f'pos="{_f(cx)} 0 {_f(cz)}" euler="0 {_f(-angle)} 0" {rgba}\n          {contact}/>')
    return "\n    ".join(out)


def to_mjcf(config: Config, timestep: float = 1e-4, servo: Servo = DEFAULT_SERVO) -> str:
    """The MJCF text of the configured walker, its servos, the ground (a plane at terrain.slope, or its
    straight pieces between ramps) and its friction. `timestep`: MuJoCo's step (s)."""
    check_exportable(config)
    b, g, te = config.body, config.ground, config.terrain
    mu = g.mu if math.isfinite(g.mu) else LARGE_FRICTION
    k, d = contact_solref(config)
    link1 = link1_inertia(config)
    thigh = b.m1 * b.l1 ** 2 / 12
    shank = b.m2 * b.l2 ** 2 / 12
    hip_lo, hip_hi = (a - math.pi for a in b.hip_range)
    knee_lo, knee_hi = b.knee_range
    contact = f'condim="3" friction="{_f(mu)} 0 0" solref="{_f(k)} {_f(d)}" solimp="0.99 0.99 0.001 0.5 2"'

    def leg(side: str, rgba: str) -> str:
        return f"""
      <body name="thigh_{side}">
        <joint name="hip_{side}" type="hinge" axis="0 -1 0" range="{_f(hip_lo)} {_f(hip_hi)}"/>
        <inertial pos="0 0 {_f(-b.l1 / 2)}" mass="{_f(b.m1)}" diaginertia="{_f(thigh)} {_f(thigh)} {TINY_INERTIA}"/>
        <geom type="capsule" fromto="0 0 0 0 0 {_f(-b.l1)}" size="0.004" rgba="{rgba}"/>
        <body name="shank_{side}" pos="0 0 {_f(-b.l1)}">
          <joint name="knee_{side}" type="hinge" axis="0 1 0" range="{_f(knee_lo)} {_f(knee_hi)}"/>
          <inertial pos="0 0 {_f(-b.l2 / 2)}" mass="{_f(b.m2)}" diaginertia="{_f(shank)} {_f(shank)} {TINY_INERTIA}"/>
          <geom type="capsule" fromto="0 0 0 0 0 {_f(-b.l2)}" size="0.004" rgba="{rgba}"/>
          <site name="knee_{side}" pos="0 0 0"/>
          <site name="foot_{side}" pos="0 0 {_f(-b.l2)}"/>
          <geom name="foot_{side}" type="sphere" pos="0 0 {_f(-b.l2)}" size="{FOOT_RADIUS}" rgba="{rgba}"
                contype="1" conaffinity="0" {contact}/>
        </body>
      </body>"""

    actuators = []
    for joint in ("hip_r", "hip_l", "knee_r", "knee_l"):
        actuators.append(f'    <velocity name="{joint}_speed" joint="{joint}" kv="{_f(servo.kv)}" '
                         f'ctrlrange="{_f(-b.omega_max)} {_f(b.omega_max)}"/>')
    for joint in ("hip_r", "hip_l", "knee_r", "knee_l"):
        lo, hi = (hip_lo, hip_hi) if joint.startswith("hip") else (knee_lo, knee_hi)
        actuators.append(f'    <position name="{joint}_angle" joint="{joint}" kp="{_f(servo.kp)}" '
                         f'ctrlrange="{_f(lo)} {_f(hi)}"/>')
    name = quoteattr(f"cpgwalk five-link walker ({config.preset} preset)")
    ramps = f" with ramps at {list(te.ramp_x)} m to {list(te.ramp_slope)} deg" if te.ramp_x else ""
    return f"""<mujoco model={name}>
  <!-- written by cpgwalk export mjcf: the configured body, its servos, a plane at terrain.slope
       = {te.slope} deg{ramps}, friction mu = {g.mu}; contact stiffness k_y = {g.k_y} N/m and damping
       b_y = {g.b_y} N s/m as MuJoCo's direct solref per kg of the body (docs/howto/mujoco.md) -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_f(timestep)}" gravity="0 0 {_f(-b.g)}" integrator="implicitfast" cone="elliptic"/>
  <default>
    <geom contype="0" conaffinity="0"/>
    <joint limited="true" armature="0" damping="0"/>
  </default>
  <worldbody>
    <light pos="0 -1 1" dir="0 1 -1"/>
    {_ground_geoms(config, contact)}
    <body name="link1" pos="0 0 0">
      <camera name="side" mode="trackcom" pos="0 -0.55 -0.08" xyaxes="1 0 0 0 0 1"/>
      <joint name="x" type="slide" axis="1 0 0" limited="false"/>
      <joint name="y" type="slide" axis="0 0 1" limited="false"/>
      <joint name="theta1" type="hinge" axis="0 -1 0" limited="false"/>
      <inertial pos="0 0 0" mass="{_f(b.m)}" diaginertia="{_f(link1)} {_f(link1)} {_f(link1)}"/>
      <geom type="sphere" size="{_f(LINK1_RADIUS)}" rgba="0.2 0.2 0.2 1"/>
      <site name="hip" pos="0 0 0"/>{leg("r", "0.85 0.2 0.2 1")}{leg("l", "0.2 0.3 0.85 1")}
    </body>
  </worldbody>
  <actuator>
{chr(10).join(actuators)}
  </actuator>
</mujoco>
"""


def start_qpos(config: Config) -> list[float]:
    """qpos at placing (docs/model.md §7): hip x, hip height above the slope, θ₁, hips, knees."""
    st = config.start
    hip_y = ground_height(config, st.hip_x) + st.hip_height
    hip = st.hip_angle - math.pi
    return [st.hip_x, hip_y, st.theta1, hip + st.hip_split / 2, st.knee_angle, hip - st.hip_split / 2, st.knee_angle]
