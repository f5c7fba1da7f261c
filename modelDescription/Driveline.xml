<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Driveline"
  guid="{8312e5e8-1949-5aa3-4b05-49622337b468}"
  description="Driveline and vehicle of the thesis (sections 2.3.6-2.3.8, eqs. 2.18-2.27): parallel, series or conventional topology, a slipping friction clutch for the ICE and a dog clutch for the EM, CVT ratio or step gearbox, road load T_vehicle with brake, and an optional flexible drive shaft (eq. 3.1, section 3.5.1)"
  author="hev-fmu developers"
  version="0.1.0"
  license="BSD-2-Clause"
  generationTool="fmi-glue 0.1.0 (from the model's Rust declaration)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="Driveline"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>

  <UnitDefinitions>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="m2"><BaseUnit m="2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="kg/m3"><BaseUnit kg="1" m="-3"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m/rad"><BaseUnit kg="1" m="2" s="-2" rad="-1"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.s"><BaseUnit kg="1" m="1" s="-1"/></Unit>
    <Unit name="N.s2/m"><BaseUnit kg="1" m="-1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Events of the model: a clutch engaging or disengaging, the ICE clutch locking up or breaking away, the vehicle stopping or starting"/>
    <Category name="logStatusWarning" description="Messages of calls that return fmi2Warning"/>
    <Category name="logStatusDiscard" description="Messages of calls that return fmi2Discard"/>
    <Category name="logStatusError" description="Messages of calls that return fmi2Error (on by default)"/>
    <Category name="logStatusFatal" description="Messages of calls that return fmi2Fatal (on by default)"/>
    <Category name="logCalls" description="A trace of every FMI call"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="100" stepSize="0.01"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="topology" valueReference="0" causality="parameter" variability="fixed"
      description="Driveline topology: 1 = parallel (ICE - clutch - CVT ratio G_ice - final drive G_f, and EM - clutch - fixed gear G_em - G_f; eqs. 2.18-2.23), 2 = series (EM - G_em - G_f to the wheels, eqs. 2.24-2.27; ICE and generator on their own genset shaft), 3 = conventional (ICE - clutch - 5-speed step gearbox - G_f, no EM: the thesis's 2.3 L reference car)">
      <Integer start="1" min="1" max="3"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="flexible_shaft" valueReference="1" causality="parameter" variability="fixed"
      description="false = stiff drive shaft (chapter 2); true = flexible drive shaft with stiffness k_shaft and damping c_shaft between the final node (where the engines connect) and the wheels (eq. 3.1, section 3.5.1)">
      <Boolean start="false"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="m_vehicle" valueReference="2" causality="parameter" variability="fixed"
      description="Vehicle mass. 1700 kg: thesis Appendix A">
      <Real start="1700" unit="kg" min="1" max="100000"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="r_wheel" valueReference="3" causality="parameter" variability="fixed"
      description="Wheel radius. 0.3 m (wheel diameter 6 dm): thesis Appendix A">
      <Real start="0.3" unit="m" min="0.05" max="2"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="I_ice" valueReference="4" causality="parameter" variability="fixed"
      description="ICE inertia (eq. 2.18). 0.1 kg.m2: thesis Appendix A">
      <Real start="0.1" unit="kg.m2" min="1e-6" max="100"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="I_em" valueReference="5" causality="parameter" variability="fixed"
      description="EM inertia (eqs. 2.21, 2.24). 0.01 kg.m2: thesis Appendix A">
      <Real start="0.01" unit="kg.m2" min="1e-6" max="100"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="I_gen" valueReference="6" causality="parameter" variability="fixed"
      description="Generator inertia on the series genset shaft (added to I_ice). 0.01 kg.m2: the thesis (2.3.5) models the generator with the EM's equations, so the EM's inertia (Appendix A) is used">
      <Real start="0.01" unit="kg.m2" min="0" max="100"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="G_f" valueReference="7" causality="parameter" variability="fixed"
      description="Final drive ratio G_f (eqs. 2.20-2.27). 4.056: a compact-car 5-speed transaxle (Hyundai M5BF2, 2004 shop manual); compact-car final drives are 3.6-4.4">
      <Real start="4.056" min="0.5" max="20"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="G_em" valueReference="8" causality="parameter" variability="fixed"
      description="Fixed EM gear ratio G_em (eqs. 2.21-2.27). 2.0: puts the EM at about 4800 rpm at the 70 km/h where the thesis's strategy disengages it (thesis 3.4), within the 6000 rpm of a Prius Gen 1 class 30-33 kW machine">
      <Real start="2" min="0.1" max="20"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="G_gear_1" valueReference="9" causality="parameter" variability="fixed"
      description="Step gearbox ratio of gear 1 (conventional topology). 3.462: Hyundai M5BF2 5-speed manual transaxle (2.0 L, 2004 shop manual), a plausible box for the thesis's 2.3 L reference car">
      <Real start="3.462" min="0.1" max="20"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="G_gear_2" valueReference="10" causality="parameter" variability="fixed"
      description="Step gearbox ratio of gear 2 (conventional topology). 2.053: Hyundai M5BF2 5-speed manual transaxle (2.0 L, 2004 shop manual), a plausible box for the thesis's 2.3 L reference car">
      <Real start="2.053" min="0.1" max="20"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="G_gear_3" valueReference="11" causality="parameter" variability="fixed"
      description="Step gearbox ratio of gear 3 (conventional topology). 1.393: Hyundai M5BF2 5-speed manual transaxle (2.0 L, 2004 shop manual), a plausible box for the thesis's 2.3 L reference car">
      <Real start="1.393" min="0.1" max="20"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="G_gear_4" valueReference="12" causality="parameter" variability="fixed"
      description="Step gearbox ratio of gear 4 (conventional topology). 1.061: Hyundai M5BF2 5-speed manual transaxle (2.0 L, 2004 shop manual), a plausible box for the thesis's 2.3 L reference car">
      <Real start="1.061" min="0.1" max="20"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="G_gear_5" valueReference="13" causality="parameter" variability="fixed"
      description="Step gearbox ratio of gear 5 (conventional topology). 0.837: Hyundai M5BF2 5-speed manual transaxle (2.0 L, 2004 shop manual), a plausible box for the thesis's 2.3 L reference car">
      <Real start="0.837" min="0.1" max="20"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="C_d" valueReference="14" causality="parameter" variability="fixed"
      description="Aerodynamic drag coefficient (a2 of 2.3.8). 0.30: PARAMETERS (NREL FASTSim, 1700 kg sedan C_d about 0.30; 2016 Prius 0.306)">
      <Real start="0.3" min="0" max="2"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="A_front" valueReference="15" causality="parameter" variability="fixed"
      description="Frontal area (a2 of 2.3.8). 2.25 m2: PARAMETERS (NREL FASTSim, 2.2-2.3 m2)">
      <Real start="2.25" unit="m2" min="0" max="20"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="C_rr" valueReference="16" causality="parameter" variability="fixed"
      description="Rolling resistance coefficient (a0 of 2.3.8). 0.010: PARAMETERS (NREL FASTSim, 0.009-0.012 for a 1700 kg sedan)">
      <Real start="0.01" min="0" max="0.1"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="F1_linear" valueReference="17" causality="parameter" variability="fixed"
      description="Linear road-load force coefficient F1 (a1 = r F1 of 2.3.8). 0: the usual quadratic fit with no linear term (the thesis's a1 is estimated; no public value for this car)">
      <Real start="0" unit="N.s/m" min="0" max="1000"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="rho_air" valueReference="18" causality="parameter" variability="fixed"
      description="Air density (a2 of 2.3.8). 1.2 kg/m3: dry air at 20 C, 1 atm (textbook)">
      <Real start="1.2" unit="kg/m3" min="0" max="2"/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="g_gravity" valueReference="19" causality="parameter" variability="fixed"
      description="Gravitational acceleration (a0 and the grade torque). 9.81 m/s2: standard">
      <Real start="9.81" unit="m/s2" min="1" max="20"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="K_brake" valueReference="20" causality="parameter" variability="fixed"
      description="Brake pedal gain K_brake of 2.3.8: brake torque at the wheels at S_brake = 1. 5000 N.m: about 1 g of deceleration for 1700 kg on 0.3 m wheels (m g r = 5003 N.m), the order of a passenger car's service brakes">
      <Real start="5000" unit="N.m" min="0" max="100000"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="k_shaft" valueReference="21" causality="parameter" variability="fixed"
      description="Drive shaft torsional stiffness k (eq. 3.1), wheel side. 15 kN.m/rad: PARAMETERS (driveline literature 10-20 kN.m/rad)">
      <Real start="15000" unit="N.m/rad" min="0" max="10000000"/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="c_shaft" valueReference="22" causality="parameter" variability="fixed"
      description="Drive shaft damping c (eq. 3.1), wheel side. 50 N.m.s/rad: PARAMETERS (driveline literature 30-100 N.m.s/rad). Must be &gt; 0 with a flexible shaft">
      <Real start="50" unit="N.m.s/rad" min="0" max="100000"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="v_init" valueReference="23" causality="parameter" variability="fixed"
      description="Vehicle speed at the start (e.g. 27.78 m/s = 100 km/h for a coast-down); coupled engines start at the speeds their ratios give">
      <Real start="0" unit="m/s" min="-100" max="100"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="omega_ice_init" valueReference="24" causality="parameter" variability="fixed"
      description="ICE speed at the start when the ICE is not coupled to the wheels (clutch open, neutral, or the series genset shaft). A non-zero value that differs from the speed a locked clutch would give (a car at rest with its engine idling) opens the clutch at the start whatever the inputs: the initial engine speed follows from the parameters alone, so a master that sets no input during initialization gets the same start">
      <Real start="0" unit="rad/s" min="0" max="2000"/></ScalarVariable>
    <!-- 26 --><ScalarVariable name="omega_em_init" valueReference="25" causality="parameter" variability="fixed"
      description="EM speed at the start when the EM clutch is open (parallel topology)">
      <Real start="0" unit="rad/s" min="-2000" max="2000"/></ScalarVariable>
    <!-- 27 --><ScalarVariable name="shaft_twist_init" valueReference="26" causality="parameter" variability="fixed"
      description="Drive shaft twist phi = theta_final - theta_wheel at the start (eq. 3.1); only with a flexible shaft (e.g. for a free-oscillation test)">
      <Real start="0" unit="rad" min="-1" max="1"/></ScalarVariable>
    <!-- 28 --><ScalarVariable name="T_ice" valueReference="100" causality="input" variability="continuous"
      description="ICE torque at its shaft (eq. 2.18), positive driving">
      <Real start="0" unit="N.m"/></ScalarVariable>
    <!-- 29 --><ScalarVariable name="T_em" valueReference="101" causality="input" variability="continuous"
      description="EM torque at its shaft (eqs. 2.21, 2.24), positive driving, negative regenerating; not used in the conventional topology">
      <Real start="0" unit="N.m"/></ScalarVariable>
    <!-- 30 --><ScalarVariable name="T_gen" valueReference="102" causality="input" variability="continuous"
      description="Generator torque on the genset shaft (series topology), negative when generating; not used in the other topologies">
      <Real start="0" unit="N.m"/></ScalarVariable>
    <!-- 31 --><ScalarVariable name="S_brake" valueReference="103" causality="input" variability="continuous"
      description="Brake signal S_brake of 2.3.8, 0 = released, 1 = full (brake torque S_brake K_brake at the wheels, opposing the motion)">
      <Real start="0" min="0" max="1"/></ScalarVariable>
    <!-- 32 --><ScalarVariable name="clutch_ice" valueReference="104" causality="input" variability="discrete"
      description="ICE clutch actuated (parallel and conventional): true = the actuator clamps the friction clutch with the capacity clutch_ice_engagement T_clutch_max; it then slips (eq. 2.18 with T_clutch = +-capacity, the slip power to E_clutch) until the speeds meet and locks; false = open, the ICE spins on its own inertia (eq. 2.18 with T_clutch = 0). Start: false, as the Controller gives it at the start of every vehicle (a hybrid starts on its EM with the engine off, the conventional car with the engine idling and the clutch open)">
      <Boolean start="false"/></ScalarVariable>
    <!-- 33 --><ScalarVariable name="clutch_em" valueReference="105" causality="input" variability="discrete"
      description="EM clutch closed (parallel topology; the thesis disengages the EM above 70 km/h). An ideal dog clutch: closing it couples the EM instantly (angular momentum conserved, the lost kinetic energy goes to E_clutch); open, the EM spins on its own inertia">
      <Boolean start="true"/></ScalarVariable>
    <!-- 34 --><ScalarVariable name="G_ice" valueReference="106" causality="input" variability="continuous"
      description="CVT ratio G_ice (2.3.7), ICE speed over propeller-shaft speed (parallel topology). A change while the ICE clutch is locked changes the ICE speed kinematically (the energy this takes is E_ratio); while it slips, only the slip">
      <Real start="1" min="0.25" max="4"/></ScalarVariable>
    <!-- 35 --><ScalarVariable name="gear" valueReference="107" causality="input" variability="discrete"
      description="Selected gear of the step gearbox (conventional topology): 1-5, 0 = neutral (the ICE clutch then carries no torque). A change while the clutch is locked changes the ICE speed kinematically (E_ratio): open the clutch to shift">
      <Integer start="1" min="0" max="5"/></ScalarVariable>
    <!-- 36 --><ScalarVariable name="road_grade" valueReference="108" causality="input" variability="continuous"
      description="Road grade angle, positive uphill: adds m g r sin(grade) to T_vehicle and scales the rolling resistance by cos(grade). The thesis (2.3.8) does not consider the slope: 0 by default">
      <Real start="0" unit="rad" min="-0.5" max="0.5"/></ScalarVariable>
    <!-- 37 --><ScalarVariable name="omega_ice" valueReference="200" causality="output" variability="continuous"
      description="ICE speed: G_ice G_f omega_final (or the gear's ratio G_f omega_final) when its clutch is locked (eqs. 2.19-2.20), its own speed when the clutch slips or is open (eq. 2.18), the genset speed in the series topology">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 38 --><ScalarVariable name="omega_em" valueReference="201" causality="output" variability="continuous"
      description="EM speed: G_em G_f omega_final when coupled (eqs. 2.23, 2.26), its own speed when its clutch is open; 0 in the conventional topology">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 39 --><ScalarVariable name="omega_gen" valueReference="202" causality="output" variability="continuous"
      description="Genset shaft speed (ICE and generator, series topology); 0 in the other topologies">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 40 --><ScalarVariable name="omega_wheel" valueReference="203" causality="output" variability="continuous"
      description="Wheel speed">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 41 --><ScalarVariable name="omega_final" valueReference="204" causality="output" variability="continuous"
      description="Speed of the final node, where the engines connect to the drive shaft, referred to the wheel side (d theta_final/dt of eq. 3.1); equals omega_wheel with a stiff shaft">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 42 --><ScalarVariable name="v_vehicle" valueReference="205" causality="output" variability="continuous"
      description="Vehicle speed r_wheel omega_wheel">
      <Real unit="m/s"/></ScalarVariable>
    <!-- 43 --><ScalarVariable name="distance" valueReference="206" causality="output" variability="continuous"
      description="Distance travelled since the start">
      <Real unit="m"/></ScalarVariable>
    <!-- 44 --><ScalarVariable name="shaft_torque" valueReference="207" causality="output" variability="continuous"
      description="Drive shaft torque at the wheels: k phi + c dphi/dt (eq. 3.1) when flexible; when stiff, the torque the shaft passes to the wheels, sum(n T) - J_final domega/dt (the analogue of eq. 2.22; a slipping ICE clutch contributes n T_clutch_ice to sum(n T))">
      <Real unit="N.m"/></ScalarVariable>
    <!-- 45 --><ScalarVariable name="shaft_twist" valueReference="208" causality="output" variability="continuous"
      description="Drive shaft twist phi = theta_final - theta_wheel (eq. 3.1); 0 with a stiff shaft">
      <Real unit="rad"/></ScalarVariable>
    <!-- 46 --><ScalarVariable name="P_tractive" valueReference="209" causality="output" variability="continuous"
      description="Tractive power delivered by the drive shaft to the wheels, shaft_torque omega_wheel">
      <Real unit="W"/></ScalarVariable>
    <!-- 47 --><ScalarVariable name="standstill" valueReference="210" causality="output" variability="discrete"
      description="True while the vehicle stands still (wheel speed exactly 0: the brake and rolling resistance hold it)">
      <Boolean/></ScalarVariable>
    <!-- 48 --><ScalarVariable name="E_ice" valueReference="211" causality="output" variability="continuous"
      description="Work done by the ICE torque since the start, integral of T_ice omega_ice">
      <Real unit="J"/></ScalarVariable>
    <!-- 49 --><ScalarVariable name="E_em" valueReference="212" causality="output" variability="continuous"
      description="Work done by the EM torque since the start, integral of T_em omega_em (negative when regenerating)">
      <Real unit="J"/></ScalarVariable>
    <!-- 50 --><ScalarVariable name="E_gen" valueReference="213" causality="output" variability="continuous"
      description="Work done by the generator torque since the start (series), negative when generating">
      <Real unit="J"/></ScalarVariable>
    <!-- 51 --><ScalarVariable name="E_brake" valueReference="214" causality="output" variability="continuous"
      description="Energy dissipated by the brake since the start">
      <Real unit="J"/></ScalarVariable>
    <!-- 52 --><ScalarVariable name="E_road" valueReference="215" causality="output" variability="continuous"
      description="Energy dissipated by the road load (rolling resistance a0, a1 v and aerodynamic drag a2 v^2) since the start">
      <Real unit="J"/></ScalarVariable>
    <!-- 53 --><ScalarVariable name="E_grade" valueReference="216" causality="output" variability="continuous"
      description="Potential energy gained on the grade since the start (m g times the height climbed)">
      <Real unit="J"/></ScalarVariable>
    <!-- 54 --><ScalarVariable name="E_shaft_damping" valueReference="217" causality="output" variability="continuous"
      description="Energy dissipated in the drive shaft damping c since the start (eq. 3.1)">
      <Real unit="J"/></ScalarVariable>
    <!-- 55 --><ScalarVariable name="E_clutch" valueReference="218" causality="output" variability="continuous"
      description="Energy dissipated in the clutches since the start: the ICE clutch's slip work, integral of T_clutch_ice clutch_ice_slip, plus the kinetic energy lost when the EM's dog clutch couples instantly (angular momentum conserved)">
      <Real unit="J"/></ScalarVariable>
    <!-- 56 --><ScalarVariable name="E_ratio" valueReference="219" causality="output" variability="continuous"
      description="Energy added to the engines' kinetic energy by ratio or gear changes with the ICE clutch locked (kinematic model, see the documentation)">
      <Real unit="J"/></ScalarVariable>
    <!-- 57 --><ScalarVariable name="E_kinetic" valueReference="220" causality="output" variability="continuous"
      description="Kinetic energy of the vehicle and of every rotating inertia now">
      <Real unit="J"/></ScalarVariable>
    <!-- 58 --><ScalarVariable name="E_shaft_potential" valueReference="221" causality="output" variability="continuous"
      description="Elastic energy in the drive shaft now, k phi^2 / 2">
      <Real unit="J"/></ScalarVariable>
    <!-- 59 --><ScalarVariable name="I_vehicle" valueReference="300" causality="calculatedParameter" variability="fixed"
      description="Vehicle inertia at the wheels, I_vehicle = r_wheel^2 m_vehicle (2.3.8)">
      <Real unit="kg.m2"/></ScalarVariable>
    <!-- 60 --><ScalarVariable name="a0" valueReference="301" causality="calculatedParameter" variability="fixed"
      description="Road-load coefficient a0 of 2.3.8 on level road (a wheel torque): r_wheel m_vehicle g_gravity C_rr">
      <Real unit="N.m"/></ScalarVariable>
    <!-- 61 --><ScalarVariable name="a1" valueReference="302" causality="calculatedParameter" variability="fixed"
      description="Road-load coefficient a1 of 2.3.8 (a wheel torque per speed): r_wheel F1_linear">
      <Real unit="N.s"/></ScalarVariable>
    <!-- 62 --><ScalarVariable name="a2" valueReference="303" causality="calculatedParameter" variability="fixed"
      description="Road-load coefficient a2 of 2.3.8 (a wheel torque per speed squared): r_wheel rho_air C_d A_front / 2">
      <Real unit="N.s2/m"/></ScalarVariable>
    <!-- 63 --><ScalarVariable name="clutch_ice_engagement" valueReference="109" causality="input" variability="continuous"
      description="Engagement of the ICE clutch, its normalized clamp force 0-1: the torque capacity is clutch_ice_engagement T_clutch_max while clutch_ice is true (0 = no capacity: open). 1 = fully engaged: with the start value, a closing clutch_ice gives a strong clutch that slips briefly and locks">
      <Real start="1" min="0" max="1"/></ScalarVariable>
    <!-- 64 --><ScalarVariable name="T_clutch_max" valueReference="27" causality="parameter" variability="fixed"
      description="Torque capacity of the fully engaged ICE clutch, engine side. 300 N.m: a passenger-car clutch is sized to about 1.25-1.5 times the engine's maximum torque (150 percent is the textbook design value), here for the thesis's 2.3 L reference engine (about 200 N.m); the 1.15 L hybrid engine (about 100 N.m) gets the same clutch, 3 times its torque (drive clutch_ice_engagement at 0.5 for 1.5 times)">
      <Real start="300" unit="N.m" min="0" max="100000"/></ScalarVariable>
    <!-- 65 --><ScalarVariable name="clutch_ice_slip" valueReference="222" causality="output" variability="continuous"
      description="Slip speed of the ICE clutch, engine side: omega_ice - n omega_final with n = G_ice G_f (parallel) or the gear's ratio G_f (conventional); 0 while locked, in neutral and in the series topology (defined also while the clutch is open)">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 66 --><ScalarVariable name="T_clutch_ice" valueReference="223" causality="output" variability="continuous"
      description="Torque the ICE clutch transmits, engine side (T_clutch of eq. 2.18): locked, T_ice - I_ice n domega_final/dt (eq. 2.22 for the stiff parallel car); slipping, the capacity clutch_ice_engagement T_clutch_max with the sign of the slip; open, 0">
      <Real unit="N.m"/></ScalarVariable>
    <!-- 67 --><ScalarVariable name="clutch_ice_state" valueReference="224" causality="output" variability="discrete"
      description="State of the ICE clutch: 0 = open (no capacity, or neutral, or the series topology), 1 = slipping, 2 = locked (lock-up when the slip reaches zero; break-away when the torque it must transmit exceeds the capacity)">
      <Integer/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="37" dependencies="32 33 34 35 63"/>
      <Unknown index="38" dependencies="32 33 34 35 63"/>
      <Unknown index="39" dependencies=""/>
      <Unknown index="40" dependencies="32 33 34 35 63"/>
      <Unknown index="41" dependencies="32 33 34 35 63"/>
      <Unknown index="42" dependencies="32 33 34 35 63"/>
      <Unknown index="43" dependencies=""/>
      <Unknown index="44" dependencies="28 29 31 32 33 34 35 36 63"/>
      <Unknown index="45" dependencies=""/>
      <Unknown index="46" dependencies="28 29 31 32 33 34 35 36 63"/>
      <Unknown index="47" dependencies="32 33 34 35 63"/>
      <Unknown index="48" dependencies=""/>
      <Unknown index="49" dependencies=""/>
      <Unknown index="50" dependencies=""/>
      <Unknown index="51" dependencies=""/>
      <Unknown index="52" dependencies=""/>
      <Unknown index="53" dependencies=""/>
      <Unknown index="54" dependencies=""/>
      <Unknown index="55" dependencies="32 33 34 35 63"/>
      <Unknown index="56" dependencies="32 33 34 35 63"/>
      <Unknown index="57" dependencies="32 33 34 35 63"/>
      <Unknown index="58" dependencies=""/>
      <Unknown index="65" dependencies="32 33 34 35 63"/>
      <Unknown index="66" dependencies="28 29 31 32 33 34 35 36 63"/>
      <Unknown index="67" dependencies="28 29 31 32 33 34 35 36 63"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
      <Unknown index="61"/>
      <Unknown index="62"/>
      <Unknown index="65"/>
      <Unknown index="66"/>
      <Unknown index="67"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
