<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="ElectricMachine"
  guid="{406ed2a4-908a-a2ae-1c58-ef3084779e8b}"
  description="Permanent-magnet DC electric machine of the thesis (section 2.3.3, eqs. 2.14-2.16) with field weakening above a base speed, fed by the battery through an ideal chopper that enforces the machine's current, torque, power and speed ratings; also the generator of the series topology (section 2.3.5) with other parameters. Defaults: a Prius NHW11 MG2 class traction machine (350 N.m, 33 kW, 6000 rpm) sized for the thesis's 273.6 V battery; the thesis's Appendix A machine is R_em 0.705, L_em 0.0091, k_em 0.44, I_motor_max 80, I_generator_max 50, omega_base T_max P_max omega_max 0. The shaft speed is an input: the driveline integrates it"
  author="hev-fmu developers"
  version="0.1.0"
  license="BSD-2-Clause"
  generationTool="fmi-glue 0.1.0 (from the model's Rust declaration)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="ElectricMachine"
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
    <Unit name="Ohm"><BaseUnit kg="1" m="2" s="-3" A="-2"/></Unit>
    <Unit name="H"><BaseUnit kg="1" m="2" s="-2" A="-2"/></Unit>
    <Unit name="N.m/A"><BaseUnit kg="1" m="2" s="-2" A="-1"/></Unit>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Events of the model: the inverter's current limit engaging or releasing"/>
    <Category name="logStatusWarning" description="Messages of calls that return fmi2Warning"/>
    <Category name="logStatusDiscard" description="Messages of calls that return fmi2Discard"/>
    <Category name="logStatusError" description="Messages of calls that return fmi2Error (on by default)"/>
    <Category name="logStatusFatal" description="Messages of calls that return fmi2Fatal (on by default)"/>
    <Category name="logCalls" description="A trace of every FMI call"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="R_em" valueReference="0" causality="parameter" variability="fixed"
      description="Armature resistance R_em (eq. 2.15). 0.0766 Ohm: copper loss 3.67 kW = 10 % of 33 kW at the rated corner (350 N.m at 218.75 A, base speed), i.e. 90 % efficiency there, the low end of the 90-95 % ORNL measured on the Prius machines (ORNL/TM-2006/423). Thesis Appendix A machine: 0.7050 Ohm">
      <Real start="0.0766" unit="Ohm" min="1e-6" max="100"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="L_em" valueReference="1" causality="parameter" variability="fixed"
      description="Armature inductance L_em (eq. 2.15). 0.00099 H: the Appendix A machine's time constant L/R = 0.0091/0.705 = 12.9 ms kept with R_em 0.0766 Ohm. Thesis Appendix A machine: 0.0091 H">
      <Real start="0.00099" unit="H" min="1e-9" max="10"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="k_em" valueReference="2" causality="parameter" variability="fixed"
      description="Magnetization k_em (eqs. 2.14-2.15) below the base speed, torque per ampere = back-EMF per rad/s. Not given by the thesis. 1.6 N.m/A: full torque (350 N.m, 218.75 A) at base speed needs k omega_base + R I = 150.9 + 16.8 = 167.6 V, 85 % of the battery's lowest terminal voltage (38 modules at SOC 0.3, 288.3 V open circuit, less 80 A x 1.14 Ohm: 197.1 V; Battery FMU defaults, ADVISOR ESS_NIMH6). Thesis Appendix A machine: 0.44 N.m/A (no-load speed 622 rad/s at 273.6 V)">
      <Real start="1.6" unit="N.m/A" min="1e-6" max="100"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="I_motor_max" valueReference="4" causality="parameter" variability="fixed"
      description="Inverter current rating while motoring (i_em at most this; the limit in force is i_limit_motor). 220 A: just above T_max/k_em = 218.75 A, so that the torque rating binds. The battery's own 80 A discharge limit (thesis 2.3.4) acts on i_batt, not here. Thesis Appendix A machine: 80 A">
      <Real start="220" unit="A" min="0" max="10000"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="I_generator_max" valueReference="5" causality="parameter" variability="fixed"
      description="Inverter current rating while generating, a positive number (i_em at least minus this; the limit in force is i_limit_generator). 220 A, as while motoring. The battery's own 50 A charge limit (thesis chapter 4) acts on i_batt, not here. Thesis Appendix A machine: 50 A">
      <Real start="220" unit="A" min="0" max="10000"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="i_em_init" valueReference="6" causality="parameter" variability="fixed"
      description="Machine current at the start (the state of eq. 2.15); must lie within the current limits. 0 A: machine at rest">
      <Real start="0" unit="A" min="-10000" max="10000"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="S_em" valueReference="20" causality="input" variability="continuous"
      description="Voltage command of the chopper, S_acc of eq. 2.16 (S_em in the thesis's nomenclature): the commanded machine voltage is S_em u_batt. Negative = reverse voltage">
      <Real start="0" min="-1" max="1"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="u_batt" valueReference="21" causality="input" variability="continuous"
      description="Battery terminal voltage, U_max f(SOC) of eq. 2.16 as the battery delivers it (the Battery FMU's u_terminal). 273.6 V: thesis 2.3.4">
      <Real start="273.6" unit="V" min="0" max="10000"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="omega_em" valueReference="22" causality="input" variability="continuous"
      description="Shaft speed omega_em (eq. 2.15), from the driveline (eq. 2.23/2.26) or, as a generator, from the engine">
      <Real start="0" unit="rad/s"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="T_em" valueReference="30" causality="output" variability="continuous"
      description="Machine torque T_em = k_eff i_em (eq. 2.14, with field weakening k_eff = k_em min(1, omega_base/|omega_em|)), positive = driving in the positive direction">
      <Real unit="N.m"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="i_em" valueReference="31" causality="output" variability="continuous"
      description="Armature current i_em (eq. 2.15), positive = motoring torque">
      <Real unit="A"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="i_batt" valueReference="32" causality="output" variability="continuous"
      description="Current drawn from the battery, positive = discharge: i_batt = (u_em/u_batt) i_em (= S_em i_em when not limited), so that u_batt i_batt = u_em i_em (ideal chopper). The Battery FMU's input i_batt">
      <Real unit="A"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="u_em" valueReference="33" causality="output" variability="continuous"
      description="Voltage applied to the machine, U_em of eqs. 2.15-2.16: S_em u_batt, or the voltage that holds the current at its limit">
      <Real unit="V"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="p_electric" valueReference="34" causality="output" variability="continuous"
      description="Electrical power into the machine, u_batt i_batt = u_em i_em, positive = taken from the battery">
      <Real unit="W"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="p_mechanical" valueReference="35" causality="output" variability="continuous"
      description="Mechanical power at the shaft, T_em omega_em, positive = delivered to the driveline">
      <Real unit="W"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="p_loss" valueReference="36" causality="output" variability="continuous"
      description="Copper losses R_em i_em^2">
      <Real unit="W"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="efficiency" valueReference="37" causality="output" variability="continuous"
      description="Conversion efficiency at the operating point: motoring T w/(T w + R i^2), generating (|T w| - R i^2)/|T w|; 0 when there is no shaft power or it does not cover the losses. In [0, 1]">
      <Real/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="back_emf" valueReference="38" causality="output" variability="continuous"
      description="Back-EMF k_eff omega_em (eq. 2.15); constant k_em omega_base above the base speed">
      <Real unit="V"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="current_limited" valueReference="39" causality="output" variability="discrete"
      description="True when the inverter applies another voltage than S_em u_batt to keep the current within [-i_limit_generator, i_limit_motor] (or cannot keep it there: overspeed)">
      <Boolean/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="E_electric" valueReference="40" causality="output" variability="continuous"
      description="Electrical energy into the machine since the start, the integral of u_em i_em (= u_batt i_batt), exact over each step">
      <Real unit="J"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="E_mechanical" valueReference="41" causality="output" variability="continuous"
      description="Mechanical energy delivered at the shaft since the start, the integral of T_em omega_em, exact over each step">
      <Real unit="J"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="E_loss" valueReference="42" causality="output" variability="continuous"
      description="Copper losses since the start, the integral of R_em i_em^2, exact over each step">
      <Real unit="J"/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="E_magnetic" valueReference="43" causality="output" variability="continuous"
      description="Energy stored in the inductance now, L_em i_em^2 / 2. Balance: E_electric = E_mechanical + E_loss + E_magnetic - L_em i_em_init^2/2">
      <Real unit="J"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="omega_base" valueReference="44" causality="parameter" variability="fixed"
      description="Base speed of field weakening (an extension of eqs. 2.14-2.15): above it k_eff = k_em omega_base/|omega_em|, so the back-EMF stays at k_em omega_base and the power at a given current is constant. 0 = no field weakening (the thesis). 94.29 rad/s (900 rpm) = P_max/T_max: the Prius NHW11 MG2's 350 N.m to about 400 rpm and 33 kW from about 1040 rpm (Toyota specifications). Thesis Appendix A machine: 0">
      <Real start="94.28571428571429" unit="rad/s" min="0" max="100000"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="T_max" valueReference="45" causality="parameter" variability="fixed"
      description="Torque rating, both directions: the current limit is at most T_max/k_eff. 0 = no torque rating. 350 N.m: Prius NHW11 MG2 (Toyota specifications). Thesis Appendix A machine: 0">
      <Real start="350" unit="N.m" min="0" max="100000"/></ScalarVariable>
    <!-- 26 --><ScalarVariable name="P_max" valueReference="46" causality="parameter" variability="fixed"
      description="Mechanical power rating, both directions: the current limit is at most P_max/(k_eff |omega_em|). 0 = no power rating. 33 kW: Prius NHW11 MG2 (Toyota specifications). Thesis Appendix A machine: 0">
      <Real start="33000" unit="W" min="0" max="10000000"/></ScalarVariable>
    <!-- 27 --><ScalarVariable name="omega_max" valueReference="47" causality="parameter" variability="fixed"
      description="Speed rating: above it the machine does not motor (the current limit in the direction of rotation is 0; generating stays allowed) and over_speed is true. 0 = no speed rating. 628.3 rad/s = 6000 rpm: Prius NHW11 MG2 (Toyota specifications); the EM turns at 525.8 rad/s at 70 km/h through the Driveline's G_em 2.0 x G_f 4.056. Thesis Appendix A machine: 0">
      <Real start="628.3185307179587" unit="rad/s" min="0" max="100000"/></ScalarVariable>
    <!-- 28 --><ScalarVariable name="k_eff" valueReference="48" causality="output" variability="continuous"
      description="Magnetization in force at the present speed, k_em min(1, omega_base/|omega_em|) (k_em without field weakening): T_em = k_eff i_em, back_emf = k_eff omega_em">
      <Real unit="N.m/A"/></ScalarVariable>
    <!-- 29 --><ScalarVariable name="i_limit_motor" valueReference="49" causality="output" variability="continuous"
      description="Upper current limit in force at the present speed (the motoring limit when omega_em &gt;= 0): min(I_motor_max, T_max/k_eff, P_max/(k_eff |omega_em|)), 0 above omega_max when omega_em &gt; 0. The most motoring torque is k_eff i_limit_motor, if the battery voltage allows k_eff omega_em + R_em i_limit_motor">
      <Real unit="A"/></ScalarVariable>
    <!-- 30 --><ScalarVariable name="i_limit_generator" valueReference="50" causality="output" variability="continuous"
      description="Lower current limit in force at the present speed, as a positive number (the generating limit when omega_em &gt;= 0; i_em at least minus this): min(I_generator_max, T_max/k_eff, P_max/(k_eff |omega_em|)), 0 above omega_max when omega_em &lt; 0">
      <Real unit="A"/></ScalarVariable>
    <!-- 31 --><ScalarVariable name="over_speed" valueReference="51" causality="output" variability="discrete"
      description="True when |omega_em| exceeds the speed rating omega_max (never when omega_max = 0): the machine refuses to motor">
      <Boolean/></ScalarVariable>
    <!-- 32 --><ScalarVariable name="r_source" valueReference="23" causality="input" variability="continuous"
      description="Internal resistance of the source behind u_batt (Battery r_internal): over a step the DC voltage falls with the machine own battery current, u_b = u_batt - r_source (d i - d i0), solved with eq. 2.15 (resistance R_em + r_source S_em^2: exact, and stable for any communication step although the sized machines are electrically fast). 0: an ideal voltage source, u_batt held over the step">
      <Real start="0" unit="Ohm" min="0" max="1000"/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="10" dependencies="9"/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies="7 8 9"/>
      <Unknown index="13" dependencies="7 8 9"/>
      <Unknown index="14" dependencies="7 8 9"/>
      <Unknown index="15" dependencies="9"/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies="9"/>
      <Unknown index="18" dependencies="9"/>
      <Unknown index="19" dependencies="7 8 9"/>
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies=""/>
      <Unknown index="23" dependencies=""/>
      <Unknown index="28" dependencies="9"/>
      <Unknown index="29" dependencies="9"/>
      <Unknown index="30" dependencies="9"/>
      <Unknown index="31" dependencies="9"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
