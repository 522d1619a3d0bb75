# Robot spec for hanoi-tamp: Unitree G1, 29 DoF (MuJoCo Menagerie unitree_g1/g1.xml, rev 1.0).
# Numbers and their sources: see `sources` at the end.
name: g1
description: Unitree G1, 29 DoF (MuJoCo Menagerie unitree_g1/g1.xml, rev 1.0)
mjcf: asset:mujoco_menagerie/unitree_g1/g1.xml
base_body: pelvis
torso_body: torso_link
imu_site: imu_in_pelvis
joints:
- name: left_hip_pitch_joint
  group: legs
  side: left
  kp: 200
  kd: 4
  torque_limit: 88
  damping: 0.5
- name: left_hip_roll_joint
  group: legs
  side: left
  kp: 200
  kd: 4
  torque_limit: 139
  damping: 0.5
- name: left_hip_yaw_joint
  group: legs
  side: left
  kp: 200
  kd: 4
  torque_limit: 88
  damping: 0.5
- name: left_knee_joint
  group: legs
  side: left
  kp: 300
  kd: 6
  torque_limit: 139
  damping: 0.5
- name: left_ankle_pitch_joint
  group: legs
  side: left
  kp: 200
  kd: 4
  torque_limit: 50
  damping: 0.5
- name: left_ankle_roll_joint
  group: legs
  side: left
  kp: 40
  kd: 2
  torque_limit: 50
  damping: 0.5
- name: right_hip_pitch_joint
  group: legs
  side: right
  kp: 200
  kd: 4
  torque_limit: 88
  damping: 0.5
- name: right_hip_roll_joint
  group: legs
  side: right
  kp: 200
  kd: 4
  torque_limit: 139
  damping: 0.5
- name: right_hip_yaw_joint
  group: legs
  side: right
  kp: 200
  kd: 4
  torque_limit: 88
  damping: 0.5
- name: right_knee_joint
  group: legs
  side: right
  kp: 300
  kd: 6
  torque_limit: 139
  damping: 0.5
- name: right_ankle_pitch_joint
  group: legs
  side: right
  kp: 200
  kd: 4
  torque_limit: 50
  damping: 0.5
- name: right_ankle_roll_joint
  group: legs
  side: right
  kp: 40
  kd: 2
  torque_limit: 50
  damping: 0.5
- name: waist_yaw_joint
  group: waist
  side: center
  kp: 300
  kd: 3
  torque_limit: 88
  damping: 0.5
- name: waist_roll_joint
  group: waist
  side: center
  kp: 300
  kd: 3
  torque_limit: 50
  damping: 0.5
- name: waist_pitch_joint
  group: waist
  side: center
  kp: 300
  kd: 3
  torque_limit: 50
  damping: 0.5
- name: left_shoulder_pitch_joint
  group: arms
  side: left
  kp: 100
  kd: 2
  torque_limit: 25
  damping: 0.2
- name: left_shoulder_roll_joint
  group: arms
  side: left
  kp: 100
  kd: 2
  torque_limit: 25
  damping: 0.2
- name: left_shoulder_yaw_joint
  group: arms
  side: left
  kp: 50
  kd: 2
  torque_limit: 25
  damping: 0.2
- name: left_elbow_joint
  group: arms
  side: left
  kp: 50
  kd: 2
  torque_limit: 25
  damping: 0.2
- name: left_wrist_roll_joint
  group: arms
  side: left
  kp: 60
  kd: 1.5
  torque_limit: 25
  damping: 0.2
- name: left_wrist_pitch_joint
  group: arms
  side: left
  kp: 60
  kd: 1.5
  torque_limit: 5
  damping: 0.2
- name: left_wrist_yaw_joint
  group: arms
  side: left
  kp: 60
  kd: 1.5
  torque_limit: 5
  damping: 0.2
- name: right_shoulder_pitch_joint
  group: arms
  side: right
  kp: 100
  kd: 2
  torque_limit: 25
  damping: 0.2
- name: right_shoulder_roll_joint
  group: arms
  side: right
  kp: 100
  kd: 2
  torque_limit: 25
  damping: 0.2
- name: right_shoulder_yaw_joint
  group: arms
  side: right
  kp: 50
  kd: 2
  torque_limit: 25
  damping: 0.2
- name: right_elbow_joint
  group: arms
  side: right
  kp: 50
  kd: 2
  torque_limit: 25
  damping: 0.2
- name: right_wrist_roll_joint
  group: arms
  side: right
  kp: 60
  kd: 1.5
  torque_limit: 25
  damping: 0.2
- name: right_wrist_pitch_joint
  group: arms
  side: right
  kp: 60
  kd: 1.5
  torque_limit: 5
  damping: 0.2
- name: right_wrist_yaw_joint
  group: arms
  side: right
  kp: 60
  kd: 1.5
  torque_limit: 5
  damping: 0.2
feet:
  left:
    body: left_ankle_roll_link
    offset:
    - 0.035
    - 0.0
    - -0.035
  right:
    body: right_ankle_roll_link
    offset:
    - 0.035
    - 0.0
    - -0.035
contact_meshes:
- left_rubber_hand
- right_rubber_hand
contact_torsional_friction: 0.03
collision_excludes:
- [pelvis, left_hip_roll_link]
- [pelvis, right_hip_roll_link]
hands:
  left:
    body: left_wrist_yaw_link
    offset:
    - 0.08
    - 0.0
    - 0.0
  right:
    body: right_wrist_yaw_link
    offset:
    - 0.08
    - 0.0
    - 0.0
camera:
  mount:
    body: torso_link
    offset:
    - 0.06
    - 0.0
    - 0.43
  pitch: 0.8
standing_pose:
  left_hip_pitch_joint: -0.31
  left_knee_joint: 0.67
  left_ankle_pitch_joint: -0.36
  right_hip_pitch_joint: -0.31
  right_knee_joint: 0.67
  right_ankle_pitch_joint: -0.36
  left_shoulder_pitch_joint: 0.2
  left_shoulder_roll_joint: 0.2
  left_elbow_joint: 1.28
  right_shoulder_pitch_joint: 0.2
  right_shoulder_roll_joint: -0.2
  right_elbow_joint: 1.28
nominal_base_height: 0.7566
fall:
  min_base_height: 0.45
  max_tilt: 1.45
sources:
  torque_limit: 'joint actuatorfrcrange of MuJoCo Menagerie unitree_g1/g1.xml (rev 1.0): hips/knees 88-139,
    ankles 50, waist 88/50/50, arms 25, wrist pitch/yaw 5 N·m'
  kp_kd: 'legs: hips 200/4, knee 300/6, ankle pitch 200/4, ankle roll 40/2 (kp N·m/rad / kd N·m·s/rad).
    unitreerobotics/unitree_rl_gym deploys G1 policies with hips 100, knee 150, ankles 40 (kd 2/4/2) and
    an older config used knee 300; those policies balance actively, while hanoi-tamp also needs the robot
    to hold a posture under constant targets (measured here: with kp 100/150/40 it falls within 2 s, with
    the gains above it stands 30 s), so the sagittal leg gains are raised. All stay below the Menagerie
    model''s kp 500 and torques are limited to the real actuators''. Waist kp 300 kd 3 and arms kp 100/100/50/50/20/20/20
    kd 2/2/2/2/1/1/1 as in unitree_rl_gym''s deploy_real config, except the wrists, raised to kp 60 kd 1.5:
    holding the palms flat on a squeezed box''s faces, at kp 20 they gave way ~0.2 rad to the box (their
    torques stay limited to 5 N·m pitch/yaw).'
  damping: assumed nominal passive damping (the Menagerie model has none); dynamics randomization scales
    it
  standing_pose: bent knees (hip pitch -0.31, knee 0.67, ankle pitch -0.36) from shared/docs/WBC_NOTES.md;
    arms as the model's stand keyframe; pelvis height with the soles on the floor computed from the foot
    spheres
  contact_meshes: the Menagerie model's rubber hands are visual only; the real robot's hands are solid, and
    with them the grip on a box is the palms', not the wrists'
  contact_torsional_friction: the rubber palm meets a box face over a patch ~4-5 cm across (friction ~1);
    2/3 x 0.045 m x 1 = 0.03 m
  collision_excludes: MuJoCo collides meshes by their convex hulls; the pelvis's hull spans the hip
    pitch motors, and in the deep hip hinge (pelvis pitched ~70 deg) it met a hip roll link's hull
    with 150-200 N, on one side only (traced, Hanoi DR seed 1017, Place; the pelvis yawed 16 deg
    and the G1 fell rising).  The two are joined through the hip pitch joint, whose range, not a
    contact, keeps them apart
  camera: 'mount on the torso link near the head camera; pitched 0.8 rad down (was 0.6) so that with the
    1.2 rad vertical field of view a tower''s floor marker stays in view at the standoff, 0.4-0.5 m away
    (at 0.6 it left the image ~0.5 m out, and the last ~10 cm of a walk ran on drifting odometry:
    skill bench GoTo to empty towers 2.7-8.6 cm off, against 2.4-5.9 cm at 0.8)'
  feet: sole centre of the four foot contact spheres, 3.5 cm ahead of and below the ankle site
  fall: pelvis below 0.45 m (standing 0.757, deepest squat ~0.54) or tilted beyond 1.45 rad (reaching
    a floor box hinges the pelvis forward ~1.25 rad); any link but the feet and hands on the floor also counts
