<?xml version="1.0"?>
<!--
  3DR Iris quadrotor, as PX4's SITL flies it: the numbers of PX4's published model
  (PX4-SITL_gazebo-classic, models/iris/iris.sdf.jinja), turned into this project's rotor
  model (the paper's Eqs. 13-14: thrust and reaction torque linear in a throttle T in [0, 1]).

  This file is the single source of truth for the vehicle's numbers: aircraft/model.py
  reads them from here for the controllers and the analytical reference model.

  From PX4's model:
    mass 1.5 kg; inertia 0.029125 / 0.029125 / 0.055225 kg m^2 about body X, Y, Z;
    four rotors (FLU, m, from the CG, 0.023 m above it):
      rotor1 (PX4 rotor_0, front right) ( 0.13, -0.22), turning ccw
      rotor2 (PX4 rotor_1, back left)   (-0.13,  0.20), turning ccw
      rotor3 (PX4 rotor_2, front left)  ( 0.13,  0.22), turning cw
      rotor4 (PX4 rotor_3, back right)  (-0.13, -0.20), turning cw
    motorConstant 5.84e-06 kg m (thrust = motorConstant * omega^2), momentConstant 0.06 m
    (reaction torque = momentConstant * thrust), maxRotVelocity 1100 rad/s,
    timeConstantUp 0.0125 s, timeConstantDown 0.025 s.

  Derived here:
    kf   = motorConstant * maxRotVelocity^2 = 5.84e-06 * 1100^2 = 7.0664 N per rotor at T = 1
           (the throttle is the rotor's share of its maximum thrust; PX4 commands rotor
           speed instead, so T = (omega / omega_max)^2);
    ktau = momentConstant * kf = 0.06 * 7.0664 = 0.423984 N m at T = 1;
    hover throttle m g / (4 kf) = 1.5 * 9.796 / (4 * 7.0664) = 0.5199;
    motor lag: JSBSim's lag_filter has one time constant, so the mean of PX4's up and down
    constants, tau = (0.0125 + 0.025) / 2 = 0.01875 s (c1 = 1 / tau = 53.3333 1/s);
    spin: a ccw rotor (seen from above) turns the body cw, so its reaction moment points
    along -Z up, which is +Z in JSBSim's body frame (X forward, Y right, Z down).
    The inertias are written in slug ft^2 (kg m^2 / 1.3558179483), as for the X8.

  Not in PX4's model, chosen here:
    isotropic body drag CdA = 0.05 m^2 (Cd about 1 on the 0.47 x 0.11 m side of its body
    box), the only way JSBSim's wind reaches the vehicle. PX4's rotor drag (linear in the
    airspeed) is not modelled;
    four landing-leg ground contacts 0.12 m below the CG, 0.10 m out along X and Y, each a
    spring of 1000 N/m (3.7 mm static deflection) with 30 N s/m of damping.

  Frames. JSBSim's structural frame is X aft, Y right, Z up (metres, CG at the origin); the
  paper's body frame S_B is X forward, Y left, Z up, so a rotor at body (x, y) sits at
  structural (-x, -y). JSBSim evaluates external force functions in lbf and moment
  functions in lbf*ft, so the SI values are scaled by rotor/lbf-per-N and rotor/lbfft-per-Nm.
-->
<fdm_config name="iris" version="2.0" release="ALPHA">
  <fileheader>
    <author> formation-sil project </author>
    <filecreationdate> 2026-12-16 </filecreationdate>
    <version> 1.0 </version>
    <description> 3DR Iris quadrotor, from PX4's SITL model </description>
  </fileheader>

  <metrics>
    <!-- The reference area is the drag area CdA (drag coefficient 1 below). -->
    <wingarea unit="M2"> 0.05 </wingarea>
    <wingspan unit="M"> 0.47 </wingspan>
    <chord unit="M"> 0.47 </chord>
    <htailarea unit="M2"> 0 </htailarea>
    <htailarm unit="M"> 0 </htailarm>
    <vtailarea unit="M2"> 0 </vtailarea>
    <vtailarm unit="M"> 0 </vtailarm>
    <location name="AERORP" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
    <location name="VRP" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </metrics>

  <mass_balance>
    <!-- PX4: 0.029125 / 0.029125 / 0.055225 kg m^2, in slug ft^2. -->
    <ixx unit="SLUG*FT2"> 0.0214814976 </ixx>
    <iyy unit="SLUG*FT2"> 0.0214814976 </iyy>
    <izz unit="SLUG*FT2"> 0.0407318697 </izz>
    <ixy unit="KG*M2"> 0 </ixy>
    <ixz unit="KG*M2"> 0 </ixz>
    <iyz unit="KG*M2"> 0 </iyz>
    <!-- PX4: 1.5 kg. -->
    <emptywt unit="KG"> 1.5 </emptywt>
    <location name="CG" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </mass_balance>

  <ground_reactions>
    <contact type="STRUCTURE" name="leg1">
      <location unit="M"> <x> 0.1 </x> <y> 0.1 </y> <z> -0.12 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 1000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 30 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="leg2">
      <location unit="M"> <x> 0.1 </x> <y> -0.1 </y> <z> -0.12 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 1000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 30 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="leg3">
      <location unit="M"> <x> -0.1 </x> <y> -0.1 </y> <z> -0.12 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 1000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 30 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="leg4">
      <location unit="M"> <x> -0.1 </x> <y> 0.1 </y> <z> -0.12 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 1000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 30 </damping_coeff>
    </contact>
  </ground_reactions>

  <propulsion/>

  <flight_control name="rotors">
    <!-- Inputs: the throttle command T_j of each rotor, 0..1. -->
    <property> fcs/rotor1/cmd-norm </property>
    <property> fcs/rotor2/cmd-norm </property>
    <property> fcs/rotor3/cmd-norm </property>
    <property> fcs/rotor4/cmd-norm </property>
    <channel name="motor lag">
      <lag_filter name="fcs/rotor1/pos-norm">
        <input>fcs/rotor1/cmd-norm</input>
        <c1> 53.3333 </c1>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </lag_filter>
      <lag_filter name="fcs/rotor2/pos-norm">
        <input>fcs/rotor2/cmd-norm</input>
        <c1> 53.3333 </c1>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </lag_filter>
      <lag_filter name="fcs/rotor3/pos-norm">
        <input>fcs/rotor3/cmd-norm</input>
        <c1> 53.3333 </c1>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </lag_filter>
      <lag_filter name="fcs/rotor4/pos-norm">
        <input>fcs/rotor4/cmd-norm</input>
        <c1> 53.3333 </c1>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </lag_filter>
    </channel>
  </flight_control>

  <aerodynamics>
    <axis name="DRAG">
      <function name="aero/force/drag_isotropic">
        <description> isotropic drag, qbar * CdA with Cd = 1 </description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <value> 1.0 </value>
        </product>
      </function>
    </axis>
    <axis name="ROLL"/>
    <axis name="PITCH"/>
    <axis name="YAW"/>
  </aerodynamics>

  <external_reactions>
    <!-- kf = motorConstant * maxRotVelocity^2, ktau = momentConstant * kf (header). -->
    <property value="7.0664"> rotor/kf-N </property>
    <property value="0.423984"> rotor/ktau-Nm </property>
    <!-- Propeller radius: PX4's model gives each rotor a 0.128 m collision radius
         (iris.sdf.jinja, rotor_N_collision). -->
    <property value="0.128"> rotor/prop-radius-m </property>
    <property value="0.2248089431"> rotor/lbf-per-N </property>
    <property value="0.7375621493"> rotor/lbfft-per-Nm </property>
    <force name="rotor1" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor1/pos-norm</property>
          <property>rotor/kf-N</property>
          <property>rotor/lbf-per-N</property>
        </product>
      </function>
      <location unit="M"> <x> -0.130000 </x> <y> 0.220000 </y> <z> 0.023000 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <moment name="rotor1-reaction" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor1/pos-norm</property>
          <property>rotor/ktau-Nm</property>
          <property>rotor/lbfft-per-Nm</property>
        </product>
      </function>
      <direction> <x> 0 </x> <y> 0 </y> <z> 1 </z> </direction>
    </moment>
    <force name="rotor2" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor2/pos-norm</property>
          <property>rotor/kf-N</property>
          <property>rotor/lbf-per-N</property>
        </product>
      </function>
      <location unit="M"> <x> 0.130000 </x> <y> -0.200000 </y> <z> 0.023000 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <moment name="rotor2-reaction" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor2/pos-norm</property>
          <property>rotor/ktau-Nm</property>
          <property>rotor/lbfft-per-Nm</property>
        </product>
      </function>
      <direction> <x> 0 </x> <y> 0 </y> <z> 1 </z> </direction>
    </moment>
    <force name="rotor3" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor3/pos-norm</property>
          <property>rotor/kf-N</property>
          <property>rotor/lbf-per-N</property>
        </product>
      </function>
      <location unit="M"> <x> -0.130000 </x> <y> -0.220000 </y> <z> 0.023000 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <moment name="rotor3-reaction" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor3/pos-norm</property>
          <property>rotor/ktau-Nm</property>
          <property>rotor/lbfft-per-Nm</property>
        </product>
      </function>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </moment>
    <force name="rotor4" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor4/pos-norm</property>
          <property>rotor/kf-N</property>
          <property>rotor/lbf-per-N</property>
        </product>
      </function>
      <location unit="M"> <x> 0.130000 </x> <y> 0.200000 </y> <z> 0.023000 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <moment name="rotor4-reaction" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor4/pos-norm</property>
          <property>rotor/ktau-Nm</property>
          <property>rotor/lbfft-per-Nm</property>
        </product>
      </function>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </moment>
  </external_reactions>
</fdm_config>
