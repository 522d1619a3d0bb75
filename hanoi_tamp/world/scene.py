"""The Humanoid Hanoi scene, composed with `mujoco.MjSpec` from a robot MJCF and an instance.

The robot's own actuators are replaced by torque motors (one per actuated
joint, limited to the spec's torque limit); the backend closes the PD loop
at the physics rate.  Boxes are free bodies with the sampled size, mass and
friction plus a 0.3 kg point mass at the centre of the bottom face.  Tower
locations are visual floor markers with a fiducial-like tag; boxes stand on
the floor and on each other.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from hanoi_tamp.errors import BadInputError
from hanoi_tamp.robots import RobotSpec
from hanoi_tamp.world.contact_solver import DEFAULT_CONTACT_SOLVER, get_contact_solver
from hanoi_tamp.world.instance import POINT_MASS, BoxSpec, HanoiInstance
from hanoi_tamp.world.randomization import DynamicsParams

PHYSICS_DT = 0.002  # 500 Hz: the lowest rate the issue allows; PD stays stable with real gains

MARKER_HALF = 0.22  # tower marker half side, m (wider than the largest box)
TAG_HALF = 0.06  # tag half side, m
# m from a tower's centre to its tag's, along the tower's -x (towards the workspace centre):
# outside the footprint of any box, so a tower with a stack on it still shows its tag
TAG_OFFSET = MARKER_HALF + TAG_HALF + 0.02
TAG_HEIGHT = 0.002  # m, the tag's white centre above the floor
STACK_GAP = 0.001  # boxes are created this far apart and settle onto each other
START_PLATFORM = "start_platform"  # geom name of the optional platform under the start stack
PLATFORM_INSET = 0.04  # m the platform's footprint is smaller than the bottom box, per side
SERVO_SUFFIX = "_servo"  # position actuator: kp * (target - q) - kd * qd
MOTOR_SUFFIX = "_motor"  # torque actuator: feed-forward torque
HEAD_CAMERA = "head"
OVERVIEW_CAMERA = "overview"
FOLLOW_CAMERA = "follow"


@dataclass
class SceneIndex:
    """Ids and addresses into the compiled model, looked up once."""

    joint_qpos: np.ndarray  # qpos address of each actuated joint (spec order)
    joint_dof: np.ndarray  # dof address of each actuated joint
    servos: np.ndarray  # PD servo actuator of each joint
    motors: np.ndarray  # feed-forward torque actuator of each joint
    base_body: int
    base_qpos: int  # address of the free joint's 7 qpos
    base_dof: int
    torso_body: int
    imu_site: int
    box_bodies: dict[str, int]
    box_qpos: dict[str, int]
    box_geoms: dict[str, int]
    robot_bodies: np.ndarray  # every body of the robot
    robot_geoms: np.ndarray  # every collision geom of the robot
    foot_geoms: dict[str, np.ndarray]  # collision geoms of each foot
    floor_geom: int
    sensor_adr: dict[str, int]
    platform_geom: int = -1  # the start platform's geom; -1: the instance has none


def _add_visuals(spec: mujoco.MjSpec) -> None:
    spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.32, 0.36, 0.40],
        rgb2=[0.26, 0.30, 0.34],
        width=300,
        height=300,
    )
    spec.add_material(name="floor", textures=["", "grid"], texrepeat=[8, 8], reflectance=0.0)
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.55, 0.7, 0.85],
        rgb2=[0.1, 0.12, 0.15],
        width=256,
        height=256,
    )
    world = spec.worldbody
    world.add_light(pos=[0, 0, 6], dir=[0, 0, -1], diffuse=[0.7, 0.7, 0.7], castshadow=True)
    world.add_light(pos=[3, -3, 5], dir=[-0.5, 0.5, -1], diffuse=[0.3, 0.3, 0.3])
    world.add_camera(name=OVERVIEW_CAMERA, pos=[0, -5.2, 4.4], xyaxes=[1, 0, 0, 0, 0.65, 0.76])


def _add_floor(spec: mujoco.MjSpec) -> None:
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0, 0, 0.05],
        material="floor",
        friction=[1.0, 0.005, 0.0001],
    )


def _add_tower_marker(spec: mujoco.MjSpec, name: str, x: float, y: float, yaw: float) -> None:
    quat = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
    marker = spec.worldbody.add_body(name=f"tower_{name}", pos=[x, y, 0], quat=quat)
    visual = {"contype": 0, "conaffinity": 0, "group": 1}
    marker.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[MARKER_HALF, MARKER_HALF, 0.001],
        pos=[0, 0, 0.001],
        rgba=[0.85, 0.75, 0.3, 1],
        **visual,
    )
    # A tag on the marker's inner edge (towards the workspace centre): black
    # square, white centre; the perception model treats it as an AprilTag.
    tag_x = -TAG_OFFSET
    marker.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[TAG_HALF, TAG_HALF, 0.0015],
        pos=[tag_x, 0, 0.0015],
        rgba=[0.05, 0.05, 0.05, 1],
        **visual,
    )
    marker.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[TAG_HALF / 2, TAG_HALF / 2, 0.002],
        pos=[tag_x, 0, TAG_HEIGHT],
        rgba=[0.95, 0.95, 0.95, 1],
        **visual,
    )
    marker.add_site(name=f"tower_{name}", pos=[0, 0, 0], size=[0.01, 0.01, 0.01], group=4)


def tower_tag_point(x: float, y: float, yaw: float) -> np.ndarray:
    """World point of the centre of the tag on the marker of a tower at (x, y, yaw)."""
    return np.array([x - TAG_OFFSET * np.cos(yaw), y - TAG_OFFSET * np.sin(yaw), TAG_HEIGHT])


def _add_box(spec: mujoco.MjSpec, box: BoxSpec, pos: np.ndarray, yaw: float, color) -> None:
    half = np.asarray(box.size) / 2
    body = spec.worldbody.add_body(
        name=box.name, pos=pos.tolist(), quat=[np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
    )
    body.add_freejoint(name=f"{box.name}_free")
    body.add_geom(
        name=box.name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=half.tolist(),
        mass=box.mass - POINT_MASS,
        friction=[box.friction, box.torsional_friction, box.rolling_friction],
        condim=6,
        rgba=color,
    )
    # The items inside: a point mass at the centre of the bottom face.
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[0.005, 0, 0],
        pos=[0, 0, -half[2] + 0.005],
        mass=POINT_MASS,
        contype=0,
        conaffinity=0,
        group=3,
    )


def _add_start_platform(spec: mujoco.MjSpec, instance: HanoiInstance) -> None:
    """A static box under the start stack, its top at ``instance.start_platform``.

    Its footprint is the bottom box's less :data:`PLATFORM_INSET` per side (at least
    5 cm square), so a robot standing off the box's face does not hit it with its toes.
    """
    height = instance.start_platform
    if height <= 0:
        return
    tower = instance.tower(instance.start_tower)
    bottom = instance.boxes[-1].size
    half = [max(0.025, bottom[k] / 2 - PLATFORM_INSET) for k in range(2)]
    yaw = tower.yaw
    body = spec.worldbody.add_body(
        name=START_PLATFORM,
        pos=[tower.x, tower.y, height / 2],
        quat=[np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)],
    )
    body.add_geom(
        name=START_PLATFORM,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[*half, height / 2],
        friction=[1.0, 0.005, 0.0001],
        rgba=[0.55, 0.55, 0.58, 1],
    )


def _replace_actuators(spec: mujoco.MjSpec, robot: RobotSpec) -> None:
    """Per joint, a PD servo (position actuator with the spec's kp, kd) and a torque motor.

    MuJoCo evaluates both at every physics step, as a motor driver would; the
    joint's actuator-force range clips their sum to the real torque limit.
    """
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for joint in robot.joints:
        limit = [-joint.torque_limit, joint.torque_limit]
        servo = spec.add_actuator(
            name=f"{joint.name}{SERVO_SUFFIX}", target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        servo.set_to_position(kp=joint.kp, kv=joint.kd)
        servo.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        spec.add_actuator(
            name=f"{joint.name}{MOTOR_SUFFIX}",
            target=joint.name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            ctrllimited=True,
            ctrlrange=limit,
        )
        mj_joint = spec.joint(joint.name)
        mj_joint.damping = [joint.damping, 0.0, 0.0]  # linear damping only
        mj_joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        mj_joint.actfrcrange = limit


def _add_robot_frames(spec: mujoco.MjSpec, robot: RobotSpec) -> None:
    mount = spec.body(robot.camera.mount.body)
    p = robot.camera.pitch
    # MuJoCo cameras look along their -z axis; this one looks along the body's +x, pitched down.
    mount.add_camera(
        name=HEAD_CAMERA,
        pos=list(robot.camera.mount.offset),
        xyaxes=[0, -1, 0, np.sin(p), 0, np.cos(p)],
        fovy=70,
    )
    spec.body(robot.base_body).add_camera(
        name=FOLLOW_CAMERA,
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=[-2.4, -2.4, 1.6],
        xyaxes=[0.707, -0.707, 0, 0.3, 0.3, 0.9],
    )
    for kind, sensor_type in (
        ("quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT),
        ("gyro", mujoco.mjtSensor.mjSENS_GYRO),
        ("acc", mujoco.mjtSensor.mjSENS_ACCELEROMETER),
    ):
        spec.add_sensor(
            name=f"ht_imu_{kind}",
            type=sensor_type,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=robot.imu_site,
        )


def box_start_positions(instance: HanoiInstance) -> dict[str, tuple[np.ndarray, float]]:
    """Initial centre and yaw of each box: stacked at the start tower, largest at the bottom."""
    tower = instance.tower(instance.start_tower)
    z = instance.start_platform
    poses = {}
    for box in reversed(instance.boxes):
        height = box.size[2]
        poses[box.name] = (np.array([tower.x, tower.y, z + height / 2 + STACK_GAP]), tower.yaw)
        z += height + STACK_GAP
    return poses


_BOX_COLORS = [
    [0.80, 0.30, 0.25, 1],
    [0.25, 0.55, 0.80, 1],
    [0.35, 0.70, 0.35, 1],
    [0.85, 0.60, 0.20, 1],
    [0.60, 0.40, 0.75, 1],
]


def _enable_contact_meshes(spec: mujoco.MjSpec, robot: RobotSpec) -> None:
    """Make the robot spec's ``contact_meshes`` collide (a real robot's hands touch things)."""
    wanted = set(robot.contact_meshes)
    found = set()
    for geom in spec.geoms:
        if geom.meshname in wanted:
            geom.contype, geom.conaffinity = 1, 1
            if robot.contact_torsional_friction is not None:
                # MuJoCo mixes friction by the maximum, so the palm's wins over a box's.
                geom.friction[1] = robot.contact_torsional_friction
            found.add(geom.meshname)
    missing = wanted - found
    if missing:
        raise BadInputError(
            f"robot {robot.name}: contact_meshes {sorted(missing)} are not meshes of its MJCF"
        )


def _exclude_collisions(spec: mujoco.MjSpec, robot: RobotSpec) -> None:
    """No contacts between the spec's ``collision_excludes`` body pairs."""
    bodies = {body.name for body in spec.bodies}
    for first, second in robot.collision_excludes:
        missing = sorted({first, second} - bodies)
        if missing:
            raise BadInputError(
                f"robot {robot.name}: collision_excludes names {missing}, not bodies of its MJCF"
            )
        exclude = spec.add_exclude()
        exclude.bodyname1, exclude.bodyname2 = first, second


def build_spec(
    instance: HanoiInstance,
    robot: RobotSpec,
    physics_dt: float = PHYSICS_DT,
    solver: str = DEFAULT_CONTACT_SOLVER,
):
    """The scene as an MjSpec (not compiled), for callers that want to add more."""
    contacts = get_contact_solver(solver)
    spec = mujoco.MjSpec.from_file(str(robot.mjcf_path()))
    for key in list(spec.keys):
        spec.delete(key)  # keyframes no longer match qpos once boxes are added
    spec.modelname = f"hanoi_{robot.name}"
    spec.option.timestep = physics_dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # Elliptic cones and a higher impratio keep a box squeezed between two hands
    # from creeping out of the grasp under its weight (soft-contact slip).
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = contacts.impratio
    # MuJoCo's noslip pass re-solves the friction forces (within the same cones) so that
    # contacts that should stick do not creep: with impratio 10 and without it, a box taken
    # from the floor slid down between the palms at 0.3-0.55 cm/s and fell out within
    # 20-26 s of carrying (Hanoi seeds 1002, 1004); with it, 0.01-0.13 cm/s.
    spec.option.noslip_iterations = contacts.noslip_iterations
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720
    _enable_contact_meshes(spec, robot)
    _exclude_collisions(spec, robot)
    _replace_actuators(spec, robot)
    _add_robot_frames(spec, robot)
    _add_visuals(spec)
    _add_floor(spec)
    for tower in instance.towers:
        _add_tower_marker(spec, tower.name, tower.x, tower.y, tower.yaw)
    _add_start_platform(spec, instance)
    starts = box_start_positions(instance)
    for i, box in enumerate(instance.boxes):
        pos, yaw = starts[box.name]
        _add_box(spec, box, pos, yaw, _BOX_COLORS[i % len(_BOX_COLORS)])
    return spec


def apply_dynamics(model: mujoco.MjModel, params: DynamicsParams, index: SceneIndex) -> None:
    """Scale the compiled robot's masses, CoMs, damping and the friction (set-up, before reset)."""
    for name, scale in params.body_mass_scale.items():
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if body >= 0:
            model.body_mass[body] *= scale
            model.body_inertia[body] *= scale
    for name, scale in params.com_scale.items():
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if body >= 0:
            model.body_ipos[body] *= scale
    for name, scale in params.joint_damping_scale.items():
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if joint >= 0:
            model.dof_damping[model.jnt_dofadr[joint]] *= scale
    for geom in (*index.robot_geoms, index.floor_geom):
        model.geom_friction[geom, 0] *= params.friction_scale


def _index(model: mujoco.MjModel, instance: HanoiInstance, robot: RobotSpec) -> SceneIndex:
    def oid(kind, name):
        return mujoco.mj_name2id(model, kind, name)

    joints = [oid(mujoco.mjtObj.mjOBJ_JOINT, j.name) for j in robot.joints]
    base = oid(mujoco.mjtObj.mjOBJ_BODY, robot.base_body)
    free = next(j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE)
    robot_bodies = np.array(
        [b for b in range(model.nbody) if b != 0 and model.body_rootid[b] == base]
    )
    robot_geoms = np.array(
        [
            g
            for g in range(model.ngeom)
            if model.geom_bodyid[g] in robot_bodies
            and (model.geom_contype[g] or model.geom_conaffinity[g])
        ]
    )
    foot_geoms = {}
    for side, frame in robot.feet.items():
        body = oid(mujoco.mjtObj.mjOBJ_BODY, frame.body)
        foot_geoms[side] = np.array([g for g in robot_geoms if model.geom_bodyid[g] == body])
    boxes = {b.name: oid(mujoco.mjtObj.mjOBJ_BODY, b.name) for b in instance.boxes}
    sensors = {
        name: model.sensor_adr[oid(mujoco.mjtObj.mjOBJ_SENSOR, f"ht_imu_{name}")]
        for name in ("quat", "gyro", "acc")
    }
    return SceneIndex(
        joint_qpos=model.jnt_qposadr[joints].copy(),
        joint_dof=model.jnt_dofadr[joints].copy(),
        servos=np.array(
            [oid(mujoco.mjtObj.mjOBJ_ACTUATOR, j.name + SERVO_SUFFIX) for j in robot.joints]
        ),
        motors=np.array(
            [oid(mujoco.mjtObj.mjOBJ_ACTUATOR, j.name + MOTOR_SUFFIX) for j in robot.joints]
        ),
        base_body=base,
        base_qpos=int(model.jnt_qposadr[free]),
        base_dof=int(model.jnt_dofadr[free]),
        torso_body=oid(mujoco.mjtObj.mjOBJ_BODY, robot.torso_body),
        imu_site=oid(mujoco.mjtObj.mjOBJ_SITE, robot.imu_site),
        box_bodies=boxes,
        box_qpos={n: int(model.jnt_qposadr[model.body_jntadr[b]]) for n, b in boxes.items()},
        box_geoms={b.name: oid(mujoco.mjtObj.mjOBJ_GEOM, b.name) for b in instance.boxes},
        robot_bodies=robot_bodies,
        robot_geoms=robot_geoms,
        foot_geoms=foot_geoms,
        floor_geom=oid(mujoco.mjtObj.mjOBJ_GEOM, "floor"),
        sensor_adr=sensors,
        platform_geom=oid(mujoco.mjtObj.mjOBJ_GEOM, START_PLATFORM),
    )


def build_scene(
    instance: HanoiInstance,
    robot: RobotSpec,
    physics_dt: float = PHYSICS_DT,
    spec_hook: Callable[[mujoco.MjSpec], None] | None = None,
    solver: str = DEFAULT_CONTACT_SOLVER,
) -> tuple[mujoco.MjModel, SceneIndex]:
    """Compile the scene of ``instance`` with ``robot``; dynamics randomization applied if set.

    ``spec_hook`` may add props (a pedestal, obstacles) to the spec before it is compiled;
    ``solver`` names one of :data:`CONTACT_SOLVERS`.
    """
    spec = build_spec(instance, robot, physics_dt, solver)
    if spec_hook is not None:
        spec_hook(spec)
    model = spec.compile()
    index = _index(model, instance, robot)
    if instance.dynamics is not None:
        apply_dynamics(model, instance.dynamics, index)
    return model, index


def robot_body_and_joint_names(robot: RobotSpec) -> tuple[list[str], list[str]]:
    """Names the dynamics randomization draws scales for (bodies and actuated joints)."""
    model = mujoco.MjModel.from_xml_path(str(robot.mjcf_path()))
    bodies = [model.body(b).name for b in range(1, model.nbody)]
    return bodies, robot.joint_names
