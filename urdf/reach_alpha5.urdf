<?xml version="1.0"?>
<!--
  reach_alpha5: the Reach Robotics Reach Alpha 5 underwater manipulator (Alpha MKII, standard configuration),
  written for uvms_pin from the manufacturer's published kinematic and dynamic properties:

    [DS] Reach Robotics, "Reach Alpha MKII - Kinematic and Dynamic Properties", Version 7, August 2022
         (published in the Robotic-Decision-Making-Lab/reach repository as
         datasheets/Reach_Alpha_MK2_Kinematic_and_Dynamic_Properties_V007.pdf).
         Table 1: standard Denavit-Hartenberg parameters (mm), theta_c = atan(40 / 145.3), a1 = sqrt(40^2 + 145.3^2).
         Table 2: link masses (kg), centres of mass (mm) and inertia tensors at the COM (kg mm^2).
         Table 3: displaced volume (L) and centre of buoyancy (mm) of each link.
    [JL] Joint position limits: Robotic-Decision-Making-Lab/reach, reach_description/config/alpha_5/joint_limits.yaml
         (axis_d: the true lower limit 0 noted in Robotic-Decision-Making-Lab/alpha,
         alpha_description/xacro/alpha.urdf.xacro); effort 9 N m and velocity 0.5 rad/s as in the manufacturer's
         description Reach-Robotics/reach_robotics_sdk, ROS2/bpl_alpha_description/urdf/alpha_5.urdf.xacro.

  Frames. The base link is DH frame {0} of [DS] Table 1 (z the axis_e axis), which is also the base frame of the
  manufacturer's description, its base module along -x: the same joint zeros and senses, the jaw tip within
  1.5 mm of that description's chain (its shoulder height 47 mm against the datasheet's d0 = 46.2 mm).
  Every moving link frame below is the datasheet's inertial frame of that link ([DS] section 2 and Figure 7):
  inertial frame {i} (i = 1..4) sits at the origin of DH frame {i-1}, rotated about z_{i-1} by the joint's DH
  angle. So the COMs, inertias and centres of buoyancy of [DS] Tables 2-3 are entered as published, and each
  joint origin below is the constant part of one DH row (Tz(d) Tx(a) Rx(alpha) Rz(offset)), the rpy computed
  from it. The joint value q is the DH variable theta_i of [DS] Table 1 (the Alpha's own joint reading):

      joint   Reach name   DH row   d (mm)   theta               a (mm)   alpha
      axis_e  base yaw     0        46.2     q_e + pi            20       pi/2
      axis_d  shoulder     1        0        q_d + theta_c - pi/2  150.705  pi
      axis_c  elbow        2        0        q_c + theta_c - pi/2  20       -pi/2
      axis_b  wrist roll   3        -180     q_b + pi/2          0        pi/2
      (tool)               4        0        -pi/2               0        0

  The jaws (Reach "axis_a", a prismatic push rod) are NOT modelled as a joint: they are held closed and belong
  to link 4, whose published mass and inertia include the interlocking jaws in the closed position ([DS]
  Table 2). The arm therefore has 4 degrees of freedom (axis_e, axis_d, axis_c, axis_b). The end-effector
  frame alpha_ee is DH frame {5} of [DS] Table 1: the jaw tip, 180 mm along the wrist-roll axis.

  Inertias: [DS] Table 2 gives I_COM in the SolidWorks convention (positive products of inertia); URDF wants the
  tensor, whose products are the negated SolidWorks values ([DS] section 2.1), converted here to kg m^2.

  Hydrodynamic geometry: one collision cylinder per moving link, diameter 40 mm (the Alpha's 40 mm actuator
  housings, cf. the 0.020 m radius cylinders of the manufacturer's description), its length chosen so that its
  volume equals the link's published displaced volume ([DS] Table 3: L = V / (pi 0.02^2)), centred at the
  published centre of buoyancy, along the link's housing. These cylinders are what uvms_pin's strip theory
  integrates (buoyancy, drag, added mass). The base link (fixed to the vehicle) has its own published mass and
  volume; uvms_pin gives links fixed to the base no hydrodynamics of their own.
-->
<robot name="reach_alpha5">
  <material name="alpha_black"><color rgba="0.3 0.3 0.3 1.0"/></material>

  <!-- Link 0 (Reach M3 inline module), fixed to the mount. [DS] Table 2 link 0: 0.234 kg,
       COM (-52.425, -7.120, -0.037) mm; Table 3: 0.157 L at (-53, -3, -1) mm -> a 40 mm cylinder 0.124937 m
       long along x. [DS] places inertial frame {0} at DH frame {0} "after the rotation pi"; these numbers are
       entered in DH frame {0} itself, where they put the module along -x as the manufacturer's description
       does (its M3 inline collision cylinder at x = -0.075 m, and Robotic-Decision-Making-Lab/alpha's
       inertial origin at x = -0.055 m). The module only adds mass to the vehicle it is fixed to. -->
  <link name="alpha_base_link">
    <inertial>
      <origin xyz="-0.052425 -0.007120 -0.000037" rpy="0 0 0"/>
      <mass value="0.234"/>
      <inertia ixx="4.501200e-05" ixy="-2.832000e-06" ixz="4.115000e-06"
               iyy="3.939320e-04" iyz="1.000000e-08" izz="3.979950e-04"/>
    </inertial>
    <visual>
      <origin xyz="-0.053 -0.003 -0.001" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.124937"/></geometry>
      <material name="alpha_black"/>
    </visual>
    <collision>
      <origin xyz="-0.053 -0.003 -0.001" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.124937"/></geometry>
    </collision>
  </link>

  <!-- axis_e: DH row 0 turns about z0 by theta_0 + pi: the offset pi is the origin's yaw. -->
  <joint name="axis_e" type="revolute">
    <parent link="alpha_base_link"/>
    <child link="alpha_link1"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="6.10" effort="9.0" velocity="0.5"/>
  </joint>

  <!-- Link 1 (M2-1-1 base rotation housing). [DS] Table 2 link 1: 0.161 kg, COM (7.746, 0.112, 25.038) mm;
       Table 3: 0.032 L at (2, -4, 31) mm -> cylinder length 0.025465 m along z1. -->
  <link name="alpha_link1">
    <inertial>
      <origin xyz="0.007746 0.000112 0.025038" rpy="0 0 0"/>
      <mass value="0.161"/>
      <inertia ixx="1.094690e-04" ixy="-8.080000e-07" ixz="-2.982800e-05"
               iyy="1.223620e-04" iyz="-5.440000e-07" izz="4.398700e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.002 -0.004 0.031" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.025465"/></geometry>
      <material name="alpha_black"/>
    </visual>
    <collision>
      <origin xyz="0.002 -0.004 0.031" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.025465"/></geometry>
    </collision>
  </link>

  <!-- axis_d: DH row 0 translation Tz(46.2 mm) Tx(20 mm), Rx(pi/2), then the offset Rz(theta_c - pi/2)
       of row 1. rpy = (pi/2, pi/2 - theta_c, 0). -->
  <joint name="axis_d" type="revolute">
    <parent link="alpha_link1"/>
    <child link="alpha_link2"/>
    <origin xyz="0.020 0 0.0462" rpy="1.5707963267948966 1.3021582029078473 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="3.49" effort="9.0" velocity="0.5"/>
  </joint>

  <!-- Link 2 (M2 upper arm, from the shoulder to the elbow: a1 = 150.705 mm along x2). [DS] Table 2 link 2:
       0.38 kg, COM (73.563, -0.091, -0.734) mm; Table 3: 0.218 L at (76, 0, -1) mm -> cylinder 0.173479 m
       along x2. -->
  <link name="alpha_link2">
    <inertial>
      <origin xyz="0.073563 -0.000091 -0.000734" rpy="0 0 0"/>
      <mass value="0.38"/>
      <inertia ixx="8.269700e-05" ixy="7.483600e-05" ixz="1.866000e-06"
               iyy="8.471480e-04" iyz="-3.170000e-07" izz="8.684830e-04"/>
    </inertial>
    <visual>
      <origin xyz="0.076 0 -0.001" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.173479"/></geometry>
      <material name="alpha_black"/>
    </visual>
    <collision>
      <origin xyz="0.076 0 -0.001" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.173479"/></geometry>
    </collision>
  </link>

  <!-- axis_c: DH row 1 translation Tx(a1 = 150.705 mm), Rx(pi), then the offset Rz(theta_c - pi/2) of row 2.
       rpy = (pi, 0, pi/2 - theta_c). -->
  <joint name="axis_c" type="revolute">
    <parent link="alpha_link2"/>
    <child link="alpha_link3"/>
    <origin xyz="0.1507053084665567 0 0" rpy="3.141592653589793 0 1.3021582029078473"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="3.22" effort="9.0" velocity="0.5"/>
  </joint>

  <!-- Link 3 (M2-1-3 elbow housing). [DS] Table 2 link 3: 0.142 kg, COM (11.188, -16.660, 0.148) mm;
       Table 3: 0.032 L at (2, -4, 29) mm -> cylinder 0.025465 m along the wrist-roll axis (y3). -->
  <link name="alpha_link3">
    <inertial>
      <origin xyz="0.011188 -0.016660 0.000148" rpy="0 0 0"/>
      <mass value="0.142"/>
      <inertia ixx="6.359600e-05" ixy="2.136300e-05" ixz="8.020000e-07"
               iyy="4.065100e-05" iyz="-3.370000e-07" izz="7.515800e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.002 -0.004 0.029" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.02" length="0.025465"/></geometry>
      <material name="alpha_black"/>
    </visual>
    <collision>
      <origin xyz="0.002 -0.004 0.029" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.02" length="0.025465"/></geometry>
    </collision>
  </link>

  <!-- axis_b: DH row 2 translation Tx(20 mm), Rx(-pi/2), then the offset Rz(pi/2) of row 3.
       rpy = (-pi/4, pi/2, pi/4). -->
  <joint name="axis_b" type="revolute">
    <parent link="alpha_link3"/>
    <child link="alpha_link4"/>
    <origin xyz="0.020 0 0" rpy="-0.7853981633974483 1.5707963267948966 0.7853981633974483"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="3.22" effort="9.0" velocity="0.5"/>
  </joint>

  <!-- Link 4 (RS1 wrist-roll module with the standard jaws, closed). [DS] Table 2 link 4: 0.355 kg,
       COM (-0.030, -1.482, -100.881) mm; Table 3: 0.134 L at (0, 0, -97) mm -> cylinder 0.106634 m along z4. -->
  <link name="alpha_link4">
    <inertial>
      <origin xyz="-0.000030 -0.001482 -0.100881" rpy="0 0 0"/>
      <mass value="0.355"/>
      <inertia ixx="6.159210e-04" ixy="-6.700000e-08" ixz="7.916000e-06"
               iyy="6.253070e-04" iyz="4.280000e-07" izz="6.257400e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.097" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.106634"/></geometry>
      <material name="alpha_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.097" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.106634"/></geometry>
    </collision>
  </link>

  <!-- The jaw tip: DH row 3 translation Tz(d3 = -180 mm), Rx(pi/2), then row 4's Rz(-pi/2).
       rpy = (pi/4, pi/2, -pi/4). -->
  <joint name="alpha_ee_joint" type="fixed">
    <parent link="alpha_link4"/>
    <child link="alpha_ee"/>
    <origin xyz="0 0 -0.180" rpy="0.7853981633974483 1.5707963267948966 -0.7853981633974483"/>
  </joint>

  <link name="alpha_ee"/>
</robot>
