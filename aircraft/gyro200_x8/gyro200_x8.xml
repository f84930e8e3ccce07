<?xml version="1.0"?>
<!--
  Gyrofly Gyro-200ED-X8 octocopter, after Castro & Santos, "A Software-in-the-Loop
  Simulation Scheme for Position Formation Flight of Multicopters" (the paper).

  This file is the single source of truth for the vehicle's numbers: aircraft/model.py
  reads them from here for the controllers and the analytical reference model.

  Frames. JSBSim's structural frame is X aft, Y right, Z up (here in metres, CG at the
  origin). The paper's body frame S_B is X forward, Y left, Z up (along the thrust), so a
  rotor at paper (x, y) sits at structural (-x, -y). The rotors are numbered and placed
  as the columns of the paper's Gamma matrix (Eq. 10): rotor 1 on the +X_B arm, then
  clockwise seen from above, 45 deg apart.

  Arm length l = 0.30 m. The paper does not give it. It is chosen to agree with Table 1:
  eight motor-and-propeller masses of about 70 g at radius l give 8 * 0.07 * l^2 = 0.050
  kg m^2, half of I3 = 0.1014 kg m^2, the other half being the hub, battery and arms,
  which is the usual split for a frame of this class (0.6 m motor to motor).

  Rotors (Eqs. 13-14). Throttle T_j in [0, 1] per rotor: fcs/rotorN/cmd-norm. The motor
  responds as a first-order lag, time constant 0.020 s (c1 = 1/0.020 = 50 1/s),
  typical of brushless motors with 10-inch propellers; its output fcs/rotorN/pos-norm
  gives thrust f_j = kf T_j along body Z up and a reaction torque s_j ktau T_j about body
  Z up, s_j = +1 for odd rotors and -1 for even ones (alternating spin, Gamma row 4).
  JSBSim evaluates external force functions in lbf and moment functions in lbf*ft, so
  the SI values are scaled by rotor/lbf-per-N and rotor/lbfft-per-Nm.

  Drag. Isotropic body drag D = qbar * CdA opposite to the air-relative velocity, with
  CdA = 0.10 m^2 (Cd about 1 on about 0.1 m^2 of arms, motors, hub and legs seen from
  any side). It is written as the reference area with a coefficient of 1; it is the only
  way wind reaches the vehicle, as JSBSim applies wind through aerodynamics only.

  Ground. Four landing-leg contacts 0.20 m below the CG, 0.15 m out along X and Y. Each
  is a spring of 2000 N/m (2.6 mm static deflection) with 50 N s/m of damping.
-->
<fdm_config name="gyro200_x8" version="2.0" release="ALPHA">
  <fileheader>
    <author> formation-sil project </author>
    <filecreationdate> 2026-12-14 </filecreationdate>
    <version> 1.0 </version>
    <description> Gyrofly Gyro-200ED-X8 octocopter, from Table 1 of the paper </description>
    <reference refID="Castro and Santos" author="D. F. Castro, D. A. Santos"
      title="A Software-in-the-Loop Simulation Scheme for Position Formation Flight of Multicopters"
      date="2016"/>
  </fileheader>

  <metrics>
    <!-- The reference area is the drag area CdA (drag coefficient 1 below). -->
    <wingarea unit="M2"> 0.10 </wingarea>
    <wingspan unit="M"> 0.60 </wingspan>
    <chord unit="M"> 0.60 </chord>
    <htailarea unit="M2"> 0 </htailarea>
    <htailarm unit="M"> 0 </htailarm>
    <vtailarea unit="M2"> 0 </vtailarea>
    <vtailarm unit="M"> 0 </vtailarm>
    <location name="AERORP" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
    <location name="VRP" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </metrics>

  <mass_balance>
    <!-- Table 1: I1 = 0.0628, I2 = 0.0762, I3 = 0.1014 kg m^2 about body X, Y, Z. Written
         in slug ft^2 (kg m^2 / 1.3558179483): JSBSim's own KG*M2 factor is rounded
         (1.35594) and would load them 0.009 % low. -->
    <ixx unit="SLUG*FT2"> 0.0463189030 </ixx>
    <iyy unit="SLUG*FT2"> 0.0562022358 </iyy>
    <izz unit="SLUG*FT2"> 0.0747888019 </izz>
    <ixy unit="KG*M2"> 0 </ixy>
    <ixz unit="KG*M2"> 0 </ixz>
    <iyz unit="KG*M2"> 0 </iyz>
    <!-- The paper's "Simulation Tests": m = 2.132 kg. -->
    <emptywt unit="KG"> 2.132 </emptywt>
    <location name="CG" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </mass_balance>

  <ground_reactions>
    <contact type="STRUCTURE" name="leg1">
      <location unit="M"> <x> 0.15 </x> <y> 0.15 </y> <z> -0.20 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 2000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 50 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="leg2">
      <location unit="M"> <x> 0.15 </x> <y> -0.15 </y> <z> -0.20 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 2000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 50 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="leg3">
      <location unit="M"> <x> -0.15 </x> <y> -0.15 </y> <z> -0.20 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 2000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 50 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="leg4">
      <location unit="M"> <x> -0.15 </x> <y> 0.15 </y> <z> -0.20 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 2000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 50 </damping_coeff>
    </contact>
  </ground_reactions>

  <propulsion/>

  <flight_control name="rotors">
    <!-- Inputs: the throttle command T_j of each rotor, 0..1. -->
    <property> fcs/rotor1/cmd-norm </property>
    <property> fcs/rotor2/cmd-norm </property>
    <property> fcs/rotor3/cmd-norm </property>
    <property> fcs/rotor4/cmd-norm </property>
    <property> fcs/rotor5/cmd-norm </property>
    <property> fcs/rotor6/cmd-norm </property>
    <property> fcs/rotor7/cmd-norm </property>
    <property> fcs/rotor8/cmd-norm </property>
    <channel name="motor lag">
      <lag_filter name="fcs/rotor1/pos-norm">
        <input>fcs/rotor1/cmd-norm</input>
        <c1> 50.0 </c1>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </lag_filter>
      <lag_filter name="fcs/rotor2/pos-norm">
        <input>fcs/rotor2/cmd-norm</input>
        <c1> 50.0 </c1>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </lag_filter>
      <lag_filter name="fcs/rotor3/pos-norm">
        <input>fcs/rotor3/cmd-norm</input>
        <c1> 50.0 </c1>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </lag_filter>
      <lag_filter name="fcs/rotor4/pos-norm">
        <input>fcs/rotor4/cmd-norm</input>
        <c1> 50.0 </c1>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </lag_filter>
      <lag_filter name="fcs/rotor5/pos-norm">
        <input>fcs/rotor5/cmd-norm</input>
        <c1> 50.0 </c1>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </lag_filter>
      <lag_filter name="fcs/rotor6/pos-norm">
        <input>fcs/rotor6/cmd-norm</input>
        <c1> 50.0 </c1>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </lag_filter>
      <lag_filter name="fcs/rotor7/pos-norm">
        <input>fcs/rotor7/cmd-norm</input>
        <c1> 50.0 </c1>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </lag_filter>
      <lag_filter name="fcs/rotor8/pos-norm">
        <input>fcs/rotor8/cmd-norm</input>
        <c1> 50.0 </c1>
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
    <!-- No aerodynamic moments; the empty axes name the moment axis system (body). -->
    <axis name="ROLL"/>
    <axis name="PITCH"/>
    <axis name="YAW"/>
  </aerodynamics>

  <external_reactions>
    <!-- Table 1: rotor thrust and reaction-torque coefficients (Eqs. 13-14). -->
    <property value="28.0269"> rotor/kf-N </property>
    <property value="0.3869"> rotor/ktau-Nm </property>
    <!-- Propeller radius: 10-inch propellers (0.254 m across), as the motor lag above
         assumes. With the 0.30 m arm it makes the vehicle 0.427 m in radius, which is what
         separates two of them (aircraft/model.py size_m). -->
    <property value="0.127"> rotor/prop-radius-m </property>
    <!-- Unit scale of JSBSim's external reactions: 1 N = 0.2248089431 lbf,
         1 N m = 0.7375621493 lbf ft. -->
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
      <location unit="M"> <x> -0.300000 </x> <y> 0.000000 </y> <z> 0.000000 </z> </location>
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
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </moment>
    <force name="rotor2" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor2/pos-norm</property>
          <property>rotor/kf-N</property>
          <property>rotor/lbf-per-N</property>
        </product>
      </function>
      <location unit="M"> <x> -0.2121320344 </x> <y> 0.2121320344 </y> <z> 0.000000 </z> </location>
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
      <location unit="M"> <x> 0.000000 </x> <y> 0.300000 </y> <z> 0.000000 </z> </location>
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
      <location unit="M"> <x> 0.2121320344 </x> <y> 0.2121320344 </y> <z> 0.000000 </z> </location>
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
      <direction> <x> 0 </x> <y> 0 </y> <z> 1 </z> </direction>
    </moment>
    <force name="rotor5" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor5/pos-norm</property>
          <property>rotor/kf-N</property>
          <property>rotor/lbf-per-N</property>
        </product>
      </function>
      <location unit="M"> <x> 0.300000 </x> <y> 0.000000 </y> <z> 0.000000 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <moment name="rotor5-reaction" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor5/pos-norm</property>
          <property>rotor/ktau-Nm</property>
          <property>rotor/lbfft-per-Nm</property>
        </product>
      </function>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </moment>
    <force name="rotor6" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor6/pos-norm</property>
          <property>rotor/kf-N</property>
          <property>rotor/lbf-per-N</property>
        </product>
      </function>
      <location unit="M"> <x> 0.2121320344 </x> <y> -0.2121320344 </y> <z> 0.000000 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <moment name="rotor6-reaction" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor6/pos-norm</property>
          <property>rotor/ktau-Nm</property>
          <property>rotor/lbfft-per-Nm</property>
        </product>
      </function>
      <direction> <x> 0 </x> <y> 0 </y> <z> 1 </z> </direction>
    </moment>
    <force name="rotor7" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor7/pos-norm</property>
          <property>rotor/kf-N</property>
          <property>rotor/lbf-per-N</property>
        </product>
      </function>
      <location unit="M"> <x> 0.000000 </x> <y> -0.300000 </y> <z> 0.000000 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <moment name="rotor7-reaction" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor7/pos-norm</property>
          <property>rotor/ktau-Nm</property>
          <property>rotor/lbfft-per-Nm</property>
        </product>
      </function>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </moment>
    <force name="rotor8" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor8/pos-norm</property>
          <property>rotor/kf-N</property>
          <property>rotor/lbf-per-N</property>
        </product>
      </function>
      <location unit="M"> <x> -0.2121320344 </x> <y> -0.2121320344 </y> <z> 0.000000 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <moment name="rotor8-reaction" frame="BODY">
      <function>
        <product>
          <property>fcs/rotor8/pos-norm</property>
          <property>rotor/ktau-Nm</property>
          <property>rotor/lbfft-per-Nm</property>
        </product>
      </function>
      <direction> <x> 0 </x> <y> 0 </y> <z> 1 </z> </direction>
    </moment>
  </external_reactions>
</fdm_config>
