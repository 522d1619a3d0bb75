# Robot spec for hanoi-tamp: Unitree H1, 19 DoF (MuJoCo Menagerie unitree_h1/h1.xml).
# Numbers and their sources: see `sources` at the end.
name: h1
description: Unitree H1, 19 DoF (MuJoCo Menagerie unitree_h1/h1.xml)
mjcf: asset:mujoco_menagerie/unitree_h1/h1.xml
base_body: pelvis
torso_body: torso_link
imu_site: imu
joints:
- name: left_hip_yaw
  group: legs
  side: left
  kp: 800
  kd: 30
  torque_limit: 200
  damping: 1.0
- name: left_hip_roll
  group: legs
  side: left
  kp: 800
  kd: 30
  torque_limit: 200
  damping: 1.0
- name: left_hip_pitch
  group: legs
  side: left
  kp: 800
  kd: 30
  torque_limit: 200
  damping: 1.0
- name: left_knee
  group: legs
  side: left
  kp: 800
  kd: 30
  torque_limit: 300
  damping: 1.0
- name: left_ankle
  group: legs
  side: left
  kp: 800
  kd: 30
  torque_limit: 40
  damping: 1.0
- name: right_hip_yaw
  group: legs
  side: right
  kp: 800
  kd: 30
  torque_limit: 200
  damping: 1.0
- name: right_hip_roll
  group: legs
  side: right
  kp: 800
  kd: 30
  torque_limit: 200
  damping: 1.0
- name: right_hip_pitch
  group: legs
  side: right
  kp: 800
  kd: 30
  torque_limit: 200
  damping: 1.0
- name: right_knee
  group: legs
  side: right
  kp: 800
  kd: 30
  torque_limit: 300
  damping: 1.0
- name: right_ankle
  group: legs
  side: right
  kp: 800
  kd: 30
  torque_limit: 40
  damping: 1.0
- name: torso
  group: waist
  side: center
  kp: 400
  kd: 15
  torque_limit: 200
  damping: 1.0
- name: left_shoulder_pitch
  group: arms
  side: left
  kp: 100
  kd: 2
  torque_limit: 40
  damping: 1.0
- name: left_shoulder_roll
  group: arms
  side: left
  kp: 100
  kd: 2
  torque_limit: 40
  damping: 1.0
- name: left_shoulder_yaw
  group: arms
  side: left
  kp: 50
  kd: 2
  torque_limit: 18
  damping: 1.0
- name: left_elbow
  group: arms
  side: left
  kp: 50
  kd: 2
  torque_limit: 18
  damping: 1.0
- name: right_shoulder_pitch
  group: arms
  side: right
  kp: 100
  kd: 2
  torque_limit: 40
  damping: 1.0
- name: right_shoulder_roll
  group: arms
  side: right
  kp: 100
  kd: 2
  torque_limit: 40
  damping: 1.0
- name: right_shoulder_yaw
  group: arms
  side: right
  kp: 50
  kd: 2
  torque_limit: 18
  damping: 1.0
- name: right_elbow
  group: arms
  side: right
  kp: 50
  kd: 2
  torque_limit: 18
  damping: 1.0
feet:
  left:
    body: left_ankle_link
    offset:
    - 0.0525
    - 0.0
    - -0.07
  right:
    body: right_ankle_link
    offset:
    - 0.0525
    - 0.0
    - -0.07
hands:
  left:
    body: left_elbow_link
    offset:
    - 0.28
    - 0.0
    - -0.015
  right:
    body: right_elbow_link
    offset:
    - 0.28
    - 0.0
    - -0.015
camera:
  mount:
    body: torso_link
    offset:
    - 0.1
    - 0.0
    - 0.65
  pitch: 0.6
standing_pose:
  left_hip_pitch: -0.267
  left_knee: 0.8
  left_ankle: -0.533
  left_elbow: 1.14
  right_hip_pitch: -0.267
  right_knee: 0.8
  right_ankle: -0.533
  right_elbow: 1.14
  left_shoulder_roll: 0.2
  right_shoulder_roll: -0.2
nominal_base_height: 0.975
fall:
  min_base_height: 0.6
  max_tilt: 0.9
sources:
  torque_limit: 'motor ctrlrange of MuJoCo Menagerie unitree_h1/h1.xml: hips 200, knee 300, ankle 40,
    torso 200, shoulder pitch/roll 40, shoulder yaw/elbow 18 N·m'
  kp_kd: 'legs kp 800 kd 30, torso kp 400 kd 15: MuJoCo Playground''s H1 (h1_mjx_feetonly.xml, kp 800
    legs / 400 torso, damping ratio 1). Measured here: with unitree_rl_gym''s H1 leg gains (150/150/150/200/40)
    the robot falls within 1.5 s under constant targets in every pose tried; with these it stands 30 s.
    Arms kp 100/100/50/50 kd 2 as in unitree_rl_gym deploy_real.'
  damping: the Menagerie model's joint damping (1.0)
  standing_pose: MuJoCo Playground's H1 home keyframe (hip pitch -0.267, knee 0.8, ankle -0.533, shoulder
    roll ±0.2, elbow 1.14); the Menagerie pose (-0.4/0.8/-0.4) puts the CoM over the heel and falls backwards
  fall: pelvis below 0.6 m (standing 0.98) or tilted beyond 0.9 rad
