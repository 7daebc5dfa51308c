decimation: 4
scene:
  num_envs: 512
  env_spacing: 2.0
  terrain:
    init_state:
      pos: !!python/tuple
      - 0.0
      - 0.0
      - 0.0
      rot: !!python/tuple
      - 1.0
      - 0.0
      - 0.0
      - 0.0
      lin_vel: !!python/tuple
      - 0.0
      - 0.0
      - 0.0
      ang_vel: !!python/tuple
      - 0.0
      - 0.0
      - 0.0
      joint_pos:
        .*: 0.0
      joint_vel:
        .*: 0.0
    spec_fn: !!python/name:mjlab.entity.entity.%3Clambda%3E ''
    articulation: null
    sort_actuators: false
    lights: !!python/tuple
    - name: sun
      body: world
      mode: fixed
      target: null
      type: directional
      castshadow: true
      pos: !!python/tuple
      - 0.0
      - 0.0
      - 1.5
      dir: !!python/tuple
      - 0.0
      - 0.0
      - -1.0
      cutoff: 45.0
      exponent: 10.0
      diffuse: null
      specular: null
      ambient: null
      active: true
      attenuation: !!python/tuple
      - 1.0
      - 0.0
      - 0.0
    cameras: !!python/tuple []
    textures: !!python/tuple
    - name: groundplane
      type: 2d
      builtin: checker
      rgb1: !!python/tuple
      - 0.2
      - 0.3
      - 0.4
      rgb2: !!python/tuple
      - 0.1
      - 0.2
      - 0.3
      width: 300
      height: 300
      mark: edge
      markrgb: !!python/tuple
      - 0.8
      - 0.8
      - 0.8
      random: 0.01
      file: null
      cubefiles: null
      gridsize: null
      gridlayout: null
      nchannel: 3
      hflip: false
      vflip: false
    materials: !!python/tuple
    - name: groundplane
      rgba: !!python/tuple
      - 1.0
      - 1.0
      - 1.0
      - 1.0
      texuniform: true
      texrepeat: !!python/tuple
      - 4.0
      - 4.0
      reflectance: 0.2
      texture: groundplane
      geom_names_expr: !!python/tuple
      - terrain$
    meshes: !!python/tuple []
    geoms: !!python/tuple []
    collisions: !!python/tuple []
    terrain_type: generator
    terrain_generator:
      seed: null
      curriculum: true
      size: !!python/tuple
      - 8.0
      - 8.0
      border_width: 20.0
      border_height: 1.0
      num_rows: 10
      num_cols: 20
      color_scheme: height
      sub_terrains:
        flat:
          proportion: 0.1
          size: !!python/tuple
          - 8.0
          - 8.0
          flat_patch_sampling: null
        rough:
          proportion: 0.3
          size: !!python/tuple
          - 8.0
          - 8.0
          flat_patch_sampling: null
          noise_range: !!python/tuple
          - 0.01
          - 0.06
          noise_step: 0.02
          downsampled_scale: null
          horizontal_scale: 0.1
          vertical_scale: 0.005
          base_thickness_ratio: 1.0
          border_width: 0.25
          scale_with_difficulty: true
        stairs_up:
          proportion: 0.3
          size: !!python/tuple
          - 8.0
          - 8.0
          flat_patch_sampling: null
          border_width: 1.0
          step_height_range: !!python/tuple
          - 0.03
          - 0.25
          step_width: 0.3
          platform_width: 2.0
          holes: false
          tread_range: !!python/tuple
          - 0.25
          - 0.35
        stairs_down:
          proportion: 0.3
          size: !!python/tuple
          - 8.0
          - 8.0
          flat_patch_sampling: null
          border_width: 1.0
          step_height_range: !!python/tuple
          - 0.03
          - 0.25
          step_width: 0.3
          platform_width: 2.0
          holes: false
          tread_range: !!python/tuple
          - 0.25
          - 0.35
      difficulty_range: !!python/tuple
      - 0.0
      - 1.0
      add_lights: true
    env_spacing: 2.0
    max_init_terrain_level: 3
    num_envs: 512
    debug_vis: false
  entities:
    robot:
      init_state:
        pos: !!python/tuple
        - 0
        - 0
        - 0.76
        rot: !!python/tuple
        - 1.0
        - 0.0
        - 0.0
        - 0.0
        lin_vel: !!python/tuple
        - 0.0
        - 0.0
        - 0.0
        ang_vel: !!python/tuple
        - 0.0
        - 0.0
        - 0.0
        joint_pos:
          .*_hip_pitch_joint: -0.312
          .*_knee_joint: 0.669
          .*_ankle_pitch_joint: -0.363
          .*_elbow_joint: 0.6
          left_shoulder_roll_joint: 0.2
          left_shoulder_pitch_joint: 0.2
          right_shoulder_roll_joint: -0.2
          right_shoulder_pitch_joint: 0.2
        joint_vel:
          .*: 0.0
      spec_fn: !!python/name:faststair.robots.feet.edited ''
      articulation:
        actuators: !!python/tuple
        - target_names_expr: !!python/tuple
          - .*_elbow_joint
          - .*_shoulder_pitch_joint
          - .*_shoulder_roll_joint
          - .*_shoulder_yaw_joint
          - .*_wrist_roll_joint
          transmission_type: !!python/object/apply:mjlab.actuator.actuator.TransmissionType
          - joint
          armature: 0.003609725
          frictionloss: null
          viscous_damping: null
          delay_min_lag: 0
          delay_max_lag: 0
          delay_hold_prob: 0.0
          delay_update_period: 0
          delay_per_env_phase: true
          stiffness: 14.25062309787429
          damping: 0.907222843292423
          effort_limit: 25.0
        - target_names_expr: !!python/tuple
          - .*_hip_pitch_joint
          - .*_hip_yaw_joint
          - waist_yaw_joint
          transmission_type: !!python/object/apply:mjlab.actuator.actuator.TransmissionType
          - joint
          armature: 0.01017752004132231
          frictionloss: null
          viscous_damping: null
          delay_min_lag: 0
          delay_max_lag: 0
          delay_hold_prob: 0.0
          delay_update_period: 0
          delay_per_env_phase: true
          stiffness: 40.17923863450712
          damping: 2.557889775413375
          effort_limit: 88.0
        - target_names_expr: !!python/tuple
          - .*_hip_roll_joint
          - .*_knee_joint
          transmission_type: !!python/object/apply:mjlab.actuator.actuator.TransmissionType
          - joint
          armature: 0.025101924999999997
          frictionloss: null
          viscous_damping: null
          delay_min_lag: 0
          delay_max_lag: 0
          delay_hold_prob: 0.0
          delay_update_period: 0
          delay_per_env_phase: true
          stiffness: 99.09842777666111
          damping: 6.308801853496639
          effort_limit: 139.0
        - target_names_expr: !!python/tuple
          - .*_wrist_pitch_joint
          - .*_wrist_yaw_joint
          transmission_type: !!python/object/apply:mjlab.actuator.actuator.TransmissionType
          - joint
          armature: 0.00425
          frictionloss: null
          viscous_damping: null
          delay_min_lag: 0
          delay_max_lag: 0
          delay_hold_prob: 0.0
          delay_update_period: 0
          delay_per_env_phase: true
          stiffness: 16.77832748089279
          damping: 1.06814150219
          effort_limit: 5.0
        - target_names_expr: !!python/tuple
          - waist_pitch_joint
          - waist_roll_joint
          transmission_type: !!python/object/apply:mjlab.actuator.actuator.TransmissionType
          - joint
          armature: 0.00721945
          frictionloss: null
          viscous_damping: null
          delay_min_lag: 0
          delay_max_lag: 0
          delay_hold_prob: 0.0
          delay_update_period: 0
          delay_per_env_phase: true
          stiffness: 28.50124619574858
          damping: 1.814445686584846
          effort_limit: 50.0
        - target_names_expr: !!python/tuple
          - .*_ankle_pitch_joint
          - .*_ankle_roll_joint
          transmission_type: !!python/object/apply:mjlab.actuator.actuator.TransmissionType
          - joint
          armature: 0.00721945
          frictionloss: null
          viscous_damping: null
          delay_min_lag: 0
          delay_max_lag: 0
          delay_hold_prob: 0.0
          delay_update_period: 0
          delay_per_env_phase: true
          stiffness: 28.50124619574858
          damping: 1.814445686584846
          effort_limit: 50.0
        soft_joint_pos_limit_factor: 0.9
      sort_actuators: false
      lights: !!python/tuple []
      cameras: !!python/tuple []
      textures: !!python/tuple []
      materials: !!python/tuple []
      meshes: !!python/tuple []
      geoms: !!python/tuple []
      collisions: !!python/tuple
      - geom_names_expr: !!python/tuple
        - .*_collision
        contype: 1
        conaffinity: 1
        condim:
          ^(left|right)_foot[1-7]_collision$: 3
          .*_collision: 1
        priority:
          ^(left|right)_foot[1-7]_collision$: 1
          .*: 0
        friction:
          ^(left|right)_foot[1-7]_collision$: !!python/tuple
          - 0.6
        solref: null
        solimp: null
        margin: null
        gap: null
        solmix: null
        disable_other_geoms: true
  sensors: !!python/tuple
  - name: foot_height_scan
    frame: !!python/tuple
    - type: site
      name: left_foot
      entity: robot
    - type: site
      name: right_foot
      entity: robot
    pattern:
      rings: !!python/tuple
      - radius: 0.03
        num_samples: 6
      include_center: true
      direction: !!python/tuple
      - 0.0
      - 0.0
      - -1.0
    ray_alignment: yaw
    max_distance: 1.0
    exclude_parent_body: true
    include_geom_groups: !!python/tuple
    - 0
    debug_vis: true
    viz:
      hit_color: !!python/tuple
      - 1.0
      - 0.0
      - 1.0
      - 0.8
      miss_color: !!python/tuple
      - 1.0
      - 0.0
      - 0.0
      - 0.4
      hit_sphere_color: !!python/tuple
      - 1.0
      - 0.0
      - 1.0
      - 1.0
      hit_sphere_radius: 0.5
      show_rays: true
      show_normals: false
      normal_color: !!python/tuple
      - 1.0
      - 1.0
      - 0.0
      - 1.0
      normal_length: 5.0
    reduction: min
  - name: feet_ground_contact
    primary:
      mode: subtree
      pattern: ^(left_ankle_roll_link|right_ankle_roll_link)$
      entity: robot
      exclude: !!python/tuple []
    secondary:
      mode: body
      pattern: terrain
      entity: null
      exclude: !!python/tuple []
    fields: !!python/tuple
    - found
    - force
    reduce: netforce
    num_slots: 1
    secondary_policy: first
    track_air_time: true
    global_frame: false
    history_length: 0
    debug: false
  - name: self_collision
    primary:
      mode: subtree
      pattern: pelvis
      entity: robot
      exclude: !!python/tuple []
    secondary:
      mode: subtree
      pattern: pelvis
      entity: robot
      exclude: !!python/tuple []
    fields: !!python/tuple
    - found
    - force
    reduce: none
    num_slots: 1
    secondary_policy: first
    track_air_time: false
    global_frame: false
    history_length: 4
    debug: false
  - name: map_scan
    frame:
      type: body
      name: pelvis
      entity: robot
    pattern:
      size: !!python/tuple
      - 1.8
      - 1.2
      resolution: 0.05
      direction: !!python/tuple
      - 0.0
      - 0.0
      - -1.0
      origin_height: 1.0
    ray_alignment: yaw
    max_distance: 3.0
    exclude_parent_body: true
    include_geom_groups: !!python/tuple
    - 0
    debug_vis: false
    viz:
      hit_color: !!python/tuple
      - 0.0
      - 1.0
      - 0.0
      - 0.8
      miss_color: !!python/tuple
      - 1.0
      - 0.0
      - 0.0
      - 0.4
      hit_sphere_color: !!python/tuple
      - 0.0
      - 1.0
      - 1.0
      - 1.0
      hit_sphere_radius: 0.5
      show_rays: false
      show_normals: false
      normal_color: !!python/tuple
      - 1.0
      - 1.0
      - 0.0
      - 1.0
      normal_length: 5.0
  - name: base_contact
    primary:
      mode: body
      pattern: ^(pelvis|torso_link)$
      entity: robot
      exclude: !!python/tuple []
    secondary:
      mode: body
      pattern: terrain
      entity: null
      exclude: !!python/tuple []
    fields: !!python/tuple
    - found
    reduce: netforce
    num_slots: 1
    secondary_policy: first
    track_air_time: false
    global_frame: false
    history_length: 0
    debug: false
  extent: 2.0
  spec_fn: null
observations:
  actor:
    terms:
      command:
        func: &id001 !!python/name:mjlab.envs.mdp.observations.generated_commands ''
        params:
          command_name: twist
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      base_ang_vel:
        func: &id002 !!python/name:mjlab.envs.mdp.observations.builtin_sensor ''
        params:
          sensor_name: robot/imu_ang_vel
        noise:
          operation: add
          _tensor_cache: {}
          n_min: -0.2
          n_max: 0.2
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      projected_gravity:
        func: &id003 !!python/name:mjlab.envs.mdp.observations.projected_gravity ''
        params: {}
        noise:
          operation: add
          _tensor_cache: {}
          n_min: -0.05
          n_max: 0.05
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      joint_pos:
        func: &id004 !!python/name:mjlab.envs.mdp.observations.joint_pos_rel ''
        params:
          biased: true
        noise:
          operation: add
          _tensor_cache: {}
          n_min: -0.01
          n_max: 0.01
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      joint_vel:
        func: &id005 !!python/name:mjlab.envs.mdp.observations.joint_vel_rel ''
        params: {}
        noise:
          operation: add
          _tensor_cache: {}
          n_min: -1.5
          n_max: 1.5
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      actions:
        func: &id006 !!python/name:mjlab.envs.mdp.observations.last_action ''
        params: {}
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      gait_clock:
        func: *id001
        params:
          command_name: foothold
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      elevation_map:
        func: &id007 !!python/name:faststair.tasks.mdp.observations.elevation_map ''
        params:
          drop_prob: 0.05
        noise:
          operation: add
          _tensor_cache: {}
          n_min: -0.02
          n_max: 0.02
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
    concatenate_terms: true
    concatenate_dim: -1
    enable_corruption: true
    history_length: null
    flatten_history_dim: true
    nan_policy: disabled
    nan_check_per_term: true
  critic:
    terms:
      command:
        func: *id001
        params:
          command_name: twist
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      base_ang_vel:
        func: *id002
        params:
          sensor_name: robot/imu_ang_vel
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      projected_gravity:
        func: *id003
        params: {}
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      joint_pos:
        func: *id004
        params: {}
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      joint_vel:
        func: *id005
        params: {}
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      actions:
        func: *id006
        params: {}
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      gait_clock:
        func: *id001
        params:
          command_name: foothold
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      elevation_map:
        func: *id007
        params: {}
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      base_lin_vel:
        func: !!python/name:mjlab.envs.mdp.observations.base_lin_vel ''
        params: {}
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      base_height:
        func: !!python/name:faststair.tasks.mdp.observations.base_height ''
        params: {}
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      foot_contact_forces:
        func: !!python/name:mjlab.tasks.velocity.mdp.observations.foot_contact_forces ''
        params:
          sensor_name: feet_ground_contact
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      joint_acc:
        func: !!python/name:faststair.tasks.mdp.observations.joint_acc ''
        params: {}
        noise: null
        clip: null
        scale: 0.001
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      joint_torques:
        func: !!python/name:faststair.tasks.mdp.observations.joint_torques ''
        params: {}
        noise: null
        clip: null
        scale: 0.01
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
      foothold_target:
        func: !!python/name:faststair.tasks.mdp.observations.foothold_target_b ''
        params: {}
        noise: null
        clip: null
        scale: null
        delay_min_lag: 0
        delay_max_lag: 0
        delay_per_env: true
        delay_hold_prob: 0.0
        delay_update_period: 0
        delay_per_env_phase: true
        history_length: 0
        flatten_history_dim: true
    concatenate_terms: true
    concatenate_dim: -1
    enable_corruption: false
    history_length: null
    flatten_history_dim: true
    nan_policy: disabled
    nan_check_per_term: true
actions:
  joint_pos:
    entity_name: robot
    clip: null
    transmission_type: !!python/object/apply:mjlab.actuator.actuator.TransmissionType
    - joint
    actuator_names: !!python/tuple
    - .*
    scale:
      .*_elbow_joint: 0.43857731392336724
      .*_shoulder_pitch_joint: 0.43857731392336724
      .*_shoulder_roll_joint: 0.43857731392336724
      .*_shoulder_yaw_joint: 0.43857731392336724
      .*_wrist_roll_joint: 0.43857731392336724
      .*_hip_pitch_joint: 0.5475464629911068
      .*_hip_yaw_joint: 0.5475464629911068
      waist_yaw_joint: 0.5475464629911068
      .*_hip_roll_joint: 0.35066146637882434
      .*_knee_joint: 0.35066146637882434
      .*_wrist_pitch_joint: 0.07450087032950714
      .*_wrist_yaw_joint: 0.07450087032950714
      waist_pitch_joint: 0.43857731392336724
      waist_roll_joint: 0.43857731392336724
      .*_ankle_pitch_joint: 0.43857731392336724
      .*_ankle_roll_joint: 0.43857731392336724
    offset: 0.0
    preserve_order: false
    use_default_offset: true
events:
  reset_base:
    func: !!python/name:mjlab.envs.mdp.events.reset_root_state_uniform ''
    params:
      pose_range:
        x: !!python/tuple
        - -0.5
        - 0.5
        y: !!python/tuple
        - -0.5
        - 0.5
        z: !!python/tuple
        - 0.01
        - 0.05
        yaw: !!python/tuple
        - -3.141592653589793
        - 3.141592653589793
      velocity_range: {}
    mode: reset
    interval_range_s: null
    is_global_time: false
    min_step_count_between_reset: 0
  reset_robot_joints:
    func: !!python/name:mjlab.envs.mdp.events.reset_joints_by_offset ''
    params:
      position_range: !!python/tuple
      - 0.0
      - 0.0
      velocity_range: !!python/tuple
      - 0.0
      - 0.0
      asset_cfg:
        name: robot
        joint_names: !!python/tuple
        - .*
        joint_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        body_names: null
        body_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        geom_names: null
        geom_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        site_names: null
        site_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        actuator_names: null
        actuator_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        tendon_names: null
        tendon_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        camera_names: null
        camera_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        light_names: null
        light_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        material_names: null
        material_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        texture_names: null
        texture_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        pair_names: null
        pair_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        preserve_order: false
    mode: reset
    interval_range_s: null
    is_global_time: false
    min_step_count_between_reset: 0
  foot_friction:
    func: !!python/name:mjlab.envs.mdp.dr.geom.geom_friction ''
    params:
      asset_cfg:
        name: robot
        joint_names: null
        joint_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        body_names: null
        body_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        geom_names: !!python/tuple
        - left_foot2_collision
        - left_foot6_collision
        - right_foot2_collision
        - right_foot6_collision
        geom_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        site_names: null
        site_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        actuator_names: null
        actuator_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        tendon_names: null
        tendon_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        camera_names: null
        camera_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        light_names: null
        light_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        material_names: null
        material_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        texture_names: null
        texture_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        pair_names: null
        pair_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        preserve_order: false
      operation: abs
      ranges: !!python/tuple
      - 0.3
      - 1.2
      shared_random: true
    mode: startup
    interval_range_s: null
    is_global_time: false
    min_step_count_between_reset: 0
  encoder_bias:
    func: !!python/name:mjlab.envs.mdp.dr.joint.encoder_bias ''
    params:
      asset_cfg:
        name: robot
        joint_names: null
        joint_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        body_names: null
        body_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        geom_names: null
        geom_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        site_names: null
        site_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        actuator_names: null
        actuator_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        tendon_names: null
        tendon_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        camera_names: null
        camera_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        light_names: null
        light_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        material_names: null
        material_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        texture_names: null
        texture_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        pair_names: null
        pair_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        preserve_order: false
      bias_range: !!python/tuple
      - -0.015
      - 0.015
    mode: startup
    interval_range_s: null
    is_global_time: false
    min_step_count_between_reset: 0
  base_com:
    func: !!python/name:mjlab.envs.mdp.dr.body.body_com_offset ''
    params:
      asset_cfg:
        name: robot
        joint_names: null
        joint_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        body_names: !!python/tuple
        - torso_link
        body_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        geom_names: null
        geom_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        site_names: null
        site_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        actuator_names: null
        actuator_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        tendon_names: null
        tendon_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        camera_names: null
        camera_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        light_names: null
        light_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        material_names: null
        material_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        texture_names: null
        texture_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        pair_names: null
        pair_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        preserve_order: false
      operation: add
      ranges:
        0: !!python/tuple
        - -0.025
        - 0.025
        1: !!python/tuple
        - -0.025
        - 0.025
        2: !!python/tuple
        - -0.03
        - 0.03
    mode: startup
    interval_range_s: null
    is_global_time: false
    min_step_count_between_reset: 0
  link_inertia:
    func: !!python/name:mjlab.envs.mdp.dr.body.pseudo_inertia ''
    params:
      alpha_range: !!python/tuple
      - -0.1
      - 0.1
      asset_cfg:
        name: robot
        joint_names: null
        joint_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        body_names: !!python/tuple
        - pelvis
        - torso_link
        - waist_.*_link
        - .*_hip_.*_link
        - .*_knee_link
        - .*_ankle_.*_link
        body_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        geom_names: null
        geom_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        site_names: null
        site_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        actuator_names: null
        actuator_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        tendon_names: null
        tendon_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        camera_names: null
        camera_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        light_names: null
        light_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        material_names: null
        material_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        texture_names: null
        texture_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        pair_names: null
        pair_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        preserve_order: false
    mode: startup
    interval_range_s: null
    is_global_time: false
    min_step_count_between_reset: 0
  restitution:
    func: !!python/name:faststair.tasks.mdp.events.geom_restitution ''
    params:
      damping_ratio_range: !!python/tuple
      - 0.5
      - 1.0
      asset_cfg:
        name: robot
        joint_names: null
        joint_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        body_names: null
        body_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        geom_names: !!python/tuple
        - left_foot2_collision
        - left_foot6_collision
        - right_foot2_collision
        - right_foot6_collision
        geom_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        site_names: null
        site_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        actuator_names: null
        actuator_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        tendon_names: null
        tendon_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        camera_names: null
        camera_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        light_names: null
        light_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        material_names: null
        material_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        texture_names: null
        texture_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        pair_names: null
        pair_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        preserve_order: false
    mode: startup
    interval_range_s: null
    is_global_time: false
    min_step_count_between_reset: 0
  pd_gains:
    func: !!python/name:mjlab.envs.mdp.dr.actuator.pd_gains ''
    params:
      kp_range: !!python/tuple
      - 0.85
      - 1.15
      kd_range: !!python/tuple
      - 0.85
      - 1.15
      asset_cfg:
        name: robot
        joint_names: null
        joint_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        body_names: null
        body_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        geom_names: null
        geom_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        site_names: null
        site_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        actuator_names: null
        actuator_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        tendon_names: null
        tendon_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        camera_names: null
        camera_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        light_names: null
        light_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        material_names: null
        material_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        texture_names: null
        texture_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        pair_names: null
        pair_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        preserve_order: false
    mode: reset
    interval_range_s: null
    is_global_time: false
    min_step_count_between_reset: 0
seed: 4153
sim:
  nconmax: 96
  njmax: 1500
  contact_sensor_maxmatch: 500
  broadphase: null
  broadphase_filter: null
  ls_parallel: null
  mujoco:
    timestep: 0.005
    integrator: implicitfast
    impratio: 1.0
    cone: pyramidal
    jacobian: auto
    solver: newton
    iterations: 10
    tolerance: 1.0e-08
    ls_iterations: 20
    ls_tolerance: 0.01
    ccd_iterations: 500
    gravity: !!python/tuple
    - 0.0
    - 0.0
    - -9.81
    disableflags: !!python/tuple []
    enableflags: !!python/tuple []
  nan_guard:
    enabled: false
    buffer_size: 100
    output_dir: /tmp/mjlab/nan_dumps
    max_envs_to_dump: 5
viewer:
  origin_type: !!python/object/apply:mjlab.viewer.viewer_config.OriginType
  - 4
  height: 240
  width: 320
  enable_reflections: true
  enable_shadows: true
  geom_group: !!python/tuple
  - 1
  - 1
  - 1
  - 0
  - 0
  - 0
  site_group: !!python/tuple
  - 1
  - 1
  - 1
  - 0
  - 0
  - 0
  env_idx: 0
  max_extra_envs: 2
  reward_bar_max_terms: 20
  distance: 3.0
  elevation: -5.0
  azimuth: 90.0
  fovy: null
  lookat: !!python/tuple
  - 0.0
  - 0.0
  - 0.0
  entity_name: robot
  body_name: torso_link
episode_length_s: 20.0
rewards:
  track_linear_velocity:
    func: !!python/name:faststair.tasks.mdp.rewards.track_planar_velocity_exp ''
    params:
      command_name: twist
      std: 0.5
    weight: 1.0
  track_angular_velocity:
    func: !!python/name:faststair.tasks.mdp.rewards.track_yaw_rate_exp ''
    params:
      command_name: twist
      std: 0.7071067811865476
    weight: 2.0
  upright:
    func: !!python/name:mjlab.tasks.velocity.mdp.rewards.upright ''
    params:
      std: 0.4472135954999579
      asset_cfg:
        name: robot
        joint_names: null
        joint_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        body_names: !!python/tuple
        - torso_link
        body_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        geom_names: null
        geom_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        site_names: null
        site_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        actuator_names: null
        actuator_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        tendon_names: null
        tendon_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        camera_names: null
        camera_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        light_names: null
        light_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        material_names: null
        material_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        texture_names: null
        texture_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        pair_names: null
        pair_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        preserve_order: false
    weight: 1.0
  pose:
    func: !!python/name:mjlab.tasks.velocity.mdp.rewards.variable_posture ''
    params:
      asset_cfg:
        name: robot
        joint_names: !!python/tuple
        - .*
        joint_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        body_names: null
        body_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        geom_names: null
        geom_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        site_names: null
        site_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        actuator_names: null
        actuator_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        tendon_names: null
        tendon_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        camera_names: null
        camera_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        light_names: null
        light_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        material_names: null
        material_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        texture_names: null
        texture_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        pair_names: null
        pair_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        preserve_order: false
      command_name: twist
      std_standing:
        .*: 0.05
      std_walking:
        .*hip_pitch.*: 0.3
        .*hip_roll.*: 0.15
        .*hip_yaw.*: 0.15
        .*knee.*: 0.35
        .*ankle_pitch.*: 0.25
        .*ankle_roll.*: 0.1
        .*waist_yaw.*: 0.2
        .*waist_roll.*: 0.08
        .*waist_pitch.*: 0.1
        .*shoulder_pitch.*: 0.15
        .*shoulder_roll.*: 0.15
        .*shoulder_yaw.*: 0.1
        .*elbow.*: 0.15
        .*wrist.*: 0.3
      std_running:
        .*hip_pitch.*: 0.5
        .*hip_roll.*: 0.2
        .*hip_yaw.*: 0.2
        .*knee.*: 0.6
        .*ankle_pitch.*: 0.35
        .*ankle_roll.*: 0.15
        .*waist_yaw.*: 0.3
        .*waist_roll.*: 0.08
        .*waist_pitch.*: 0.2
        .*shoulder_pitch.*: 0.5
        .*shoulder_roll.*: 0.2
        .*shoulder_yaw.*: 0.15
        .*elbow.*: 0.35
        .*wrist.*: 0.3
      walking_threshold: 0.05
      running_threshold: 1.5
    weight: 1.0
  body_ang_vel:
    func: !!python/name:mjlab.tasks.velocity.mdp.rewards.body_angular_velocity_penalty ''
    params:
      asset_cfg:
        name: robot
        joint_names: null
        joint_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        body_names: !!python/tuple
        - torso_link
        body_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        geom_names: null
        geom_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        site_names: null
        site_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        actuator_names: null
        actuator_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        tendon_names: null
        tendon_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        camera_names: null
        camera_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        light_names: null
        light_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        material_names: null
        material_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        texture_names: null
        texture_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        pair_names: null
        pair_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        preserve_order: false
    weight: -0.05
  angular_momentum:
    func: !!python/name:mjlab.tasks.velocity.mdp.rewards.angular_momentum_penalty ''
    params:
      sensor_name: robot/root_angmom
    weight: -0.02
  dof_pos_limits:
    func: !!python/name:mjlab.envs.mdp.rewards.joint_pos_limits ''
    params: {}
    weight: -1.0
  action_rate_l2:
    func: !!python/name:mjlab.envs.mdp.rewards.action_rate_l2 ''
    params: {}
    weight: -0.1
  air_time:
    func: !!python/name:mjlab.tasks.velocity.mdp.rewards.feet_air_time ''
    params:
      sensor_name: feet_ground_contact
      threshold_min: 0.05
      threshold_max: 0.5
      command_name: twist
      command_threshold: 0.5
    weight: 0.0
  foot_clearance:
    func: !!python/name:mjlab.tasks.velocity.mdp.rewards.feet_clearance ''
    params:
      target_height: 0.1
      height_sensor_name: foot_height_scan
      command_name: twist
      command_threshold: 0.05
      asset_cfg:
        name: robot
        joint_names: null
        joint_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        body_names: null
        body_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        geom_names: null
        geom_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        site_names: !!python/tuple
        - left_foot
        - right_foot
        site_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        actuator_names: null
        actuator_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        tendon_names: null
        tendon_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        camera_names: null
        camera_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        light_names: null
        light_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        material_names: null
        material_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        texture_names: null
        texture_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        pair_names: null
        pair_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        preserve_order: false
    weight: -2.0
  foot_swing_height:
    func: !!python/name:faststair.tasks.mdp.rewards.feet_swing_height ''
    params:
      sensor_name: feet_ground_contact
      height_sensor_name: foot_height_scan
      target_height: 0.1
      command_name: twist
      command_threshold: 0.05
    weight: -0.25
  foot_slip:
    func: !!python/name:mjlab.tasks.velocity.mdp.rewards.feet_slip ''
    params:
      sensor_name: feet_ground_contact
      command_name: twist
      command_threshold: 0.05
      asset_cfg:
        name: robot
        joint_names: null
        joint_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        body_names: null
        body_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        geom_names: null
        geom_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        site_names: !!python/tuple
        - left_foot
        - right_foot
        site_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        actuator_names: null
        actuator_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        tendon_names: null
        tendon_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        camera_names: null
        camera_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        light_names: null
        light_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        material_names: null
        material_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        texture_names: null
        texture_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        pair_names: null
        pair_ids: !!python/object/apply:builtins.slice
        - null
        - null
        - null
        preserve_order: false
    weight: -0.1
  soft_landing:
    func: !!python/name:mjlab.tasks.velocity.mdp.rewards.soft_landing ''
    params:
      sensor_name: feet_ground_contact
      command_name: twist
      command_threshold: 0.05
    weight: -1.0e-05
  self_collisions:
    func: !!python/name:mjlab.tasks.velocity.mdp.rewards.self_collision_cost ''
    params:
      sensor_name: self_collision
      force_threshold: 10.0
    weight: -1.0
  base_height_wrt_feet:
    func: !!python/name:faststair.tasks.mdp.rewards.base_height_wrt_feet_exp ''
    params:
      target: 0.75
      std: 0.1
    weight: 0.4
  action_smoothness:
    func: !!python/name:mjlab.envs.mdp.rewards.action_acc_l2 ''
    params: {}
    weight: -0.0025
  joint_acc_l2:
    func: !!python/name:mjlab.envs.mdp.rewards.joint_acc_l2 ''
    params: {}
    weight: -5.0e-07
  joint_torques_l2:
    func: !!python/name:mjlab.envs.mdp.rewards.joint_torques_l2 ''
    params: {}
    weight: -4.0e-07
  torque_rate_l2:
    func: !!python/name:faststair.tasks.mdp.rewards.torque_rate_l2 ''
    params: {}
    weight: -1.5e-07
  joint_power:
    func: !!python/name:faststair.tasks.mdp.rewards.joint_power_l1 ''
    params: {}
    weight: -2.5e-07
  base_lin_acc_l2:
    func: !!python/name:faststair.tasks.mdp.rewards.base_lin_acc_l2 ''
    params: {}
    weight: -0.002
  projected_gravity_l2:
    func: !!python/name:mjlab.envs.mdp.rewards.flat_orientation_l2 ''
    params: {}
    weight: -0.15
  feet_stumble:
    func: !!python/name:faststair.tasks.mdp.rewards.feet_stumble ''
    params: {}
    weight: -1.5
  foothold:
    func: !!python/name:faststair.tasks.mdp.rewards.foothold_tracking_exp ''
    params: {}
    weight: 0.6
  feet_phase:
    func: !!python/name:faststair.tasks.mdp.rewards.feet_phase_travel_exp ''
    params:
      travel_std: 0.5
    weight: 5.0
terminations:
  time_out:
    func: !!python/name:mjlab.envs.mdp.terminations.time_out ''
    params: {}
    time_out: true
  fell_over:
    func: !!python/name:mjlab.envs.mdp.terminations.bad_orientation ''
    params:
      limit_angle: 1.2217304763960306
    time_out: false
  out_of_terrain_bounds:
    func: !!python/name:mjlab.tasks.velocity.mdp.terminations.out_of_terrain_bounds ''
    params: {}
    time_out: true
  base_contact:
    func: !!python/name:mjlab.tasks.velocity.mdp.terminations.illegal_contact ''
    params:
      sensor_name: base_contact
    time_out: false
commands:
  twist:
    resampling_time_range: !!python/tuple
    - 10.0
    - 10.0
    debug_vis: true
    entity_name: robot
    heading_command: true
    heading_control_stiffness: 0.5
    rel_standing_envs: 0.1
    rel_heading_envs: 0.3
    rel_world_envs: 0.0
    rel_forward_envs: 0.2
    init_velocity_prob: 0.0
    ranges:
      lin_vel_x: !!python/tuple
      - -0.3
      - 1.0
      lin_vel_y: !!python/tuple
      - -0.3
      - 0.3
      ang_vel_z: !!python/tuple
      - -1.0
      - 1.0
      heading: !!python/tuple
      - -3.141592653589793
      - 3.141592653589793
    viz:
      z_offset: 1.15
      scale: 0.5
  foothold:
    resampling_time_range: !!python/tuple
    - 10.0
    - 10.0
    debug_vis: false
    planner:
      resolution: 0.05
      map_size: !!python/tuple
      - 1.8
      - 1.2
      window: !!python/tuple
      - 0.6
      - 0.6
      alpha: !!python/tuple
      - 1.0
      - 10.0
      - 3.0
      z0: 0.67
      step_width: 0.24
      pelvis_width: 0.24
      foot_size: !!python/tuple
      - 0.2
      - 0.07
      gravity: 9.81
      compile: false
    foot_sites: !!python/tuple
    - left_foot
    - right_foot
    entity_name: robot
    sensor_name: map_scan
    twist_name: twist
    gait_freq_range: !!python/tuple
    - 1.0
    - 1.5
    swing_clearance: 0.08
    sync_planner_timing: false
    compile_planner: null
curriculum:
  terrain_levels:
    func: !!python/name:mjlab.tasks.velocity.mdp.curriculums.terrain_levels_vel ''
    params:
      command_name: twist
  penalty_curriculum:
    func: !!python/name:faststair.tasks.mdp.curriculums.penalty_curriculum ''
    params:
      start: 0.1
metrics:
  mean_action_acc:
    func: !!python/name:mjlab.envs.mdp.metrics.mean_action_acc ''
    params: {}
    per_substep: false
    reduce: mean
recorders: {}
is_finite_horizon: false
auto_reset: true
scale_rewards_by_dt: true
