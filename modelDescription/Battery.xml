<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Battery"
  guid="{042db77c-161f-35f2-eb2d-4b4dd1f72cf6}"
  description="NiMH traction battery of the thesis (section 2.3.4): SOC by coulomb counting (eq. 2.17), terminal voltage from an open-circuit-voltage curve f(SOC) (eq. 2.16) and an internal resistance, with BMS current and SOC limits"
  author="hev-fmu developers"
  version="0.1.0"
  license="BSD-2-Clause"
  generationTool="fmi-glue 0.1.0 (from the model's Rust declaration)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="Battery"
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
    <Unit name="A.h"><BaseUnit s="1" A="1" factor="3600"/></Unit>
    <Unit name="Ohm"><BaseUnit kg="1" m="2" s="-3" A="-2"/></Unit>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Events of the model: a BMS limit engaging or releasing"/>
    <Category name="logStatusWarning" description="Messages of calls that return fmi2Warning"/>
    <Category name="logStatusDiscard" description="Messages of calls that return fmi2Discard"/>
    <Category name="logStatusError" description="Messages of calls that return fmi2Error (on by default)"/>
    <Category name="logStatusFatal" description="Messages of calls that return fmi2Fatal (on by default)"/>
    <Category name="logCalls" description="A trace of every FMI call"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="600" stepSize="1"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="SOC_init" valueReference="0" causality="parameter" variability="fixed"
      description="State of charge at the start (eq. 2.17). 0.6 = the thesis's optimization start (chapter 4)">
      <Real start="0.6" min="0" max="1"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="Q_max" valueReference="1" causality="parameter" variability="fixed"
      description="Capacity Q_max (eq. 2.17). 6.2 Ah: thesis 2.3.4 (Prius NHW11 pack)">
      <Real start="6.2" unit="A.h" min="0.01" max="1000"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="n_modules" valueReference="2" causality="parameter" variability="fixed"
      description="Modules in series. 38 x 7.2 V = 273.6 V nominal: thesis 2.3.4 / Appendix A">
      <Integer start="38" min="1" max="1000"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="R_module_discharge" valueReference="3" causality="parameter" variability="fixed"
      description="Internal resistance per module while discharging. 0.030 Ohm: middle of the 0.027-0.038 Ohm of NREL ADVISOR ESS_NIMH6">
      <Real start="0.03" unit="Ohm" min="0" max="1"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="R_module_charge" valueReference="4" causality="parameter" variability="fixed"
      description="Internal resistance per module while charging. 0.020 Ohm: NREL ADVISOR ESS_NIMH6">
      <Real start="0.02" unit="Ohm" min="0" max="1"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="I_discharge_max" valueReference="5" causality="parameter" variability="fixed"
      description="BMS discharge current limit. 80 A: thesis 2.3.4">
      <Real start="80" unit="A" min="0" max="10000"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="I_charge_max" valueReference="6" causality="parameter" variability="fixed"
      description="BMS charge current limit (a positive number). 50 A: thesis chapter 4 (about 17 kW)">
      <Real start="50" unit="A" min="0" max="10000"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="SOC_min" valueReference="7" causality="parameter" variability="fixed"
      description="BMS lower SOC limit: at or below it the pack delivers no current (charging remains possible). 0.1: a protection limit below the strategies' windows (40-80 %, thesis 3.4)">
      <Real start="0.1" min="0" max="1"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="SOC_max" valueReference="8" causality="parameter" variability="fixed"
      description="BMS upper SOC limit: at or above it the pack accepts no charge. 0.9: protection limit against overcharge (thesis 2.3.4)">
      <Real start="0.9" min="0" max="1"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="eta_coulomb" valueReference="9" causality="parameter" variability="fixed"
      description="Coulombic efficiency while charging. 1 = eq. 2.17 as written; NREL ADVISOR ESS_NIMH6 gives about 0.9">
      <Real start="1" min="0.01" max="1"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="ocv_table" valueReference="10" causality="parameter" variability="fixed"
      description="Open-circuit voltage per module over SOC (f(SOC) of eq. 2.16), a CSV file 'soc,ocv_module_V' with SOC from 0 to 1; relative to the FMU's resources folder, or absolute. Default: NREL ADVISOR ESS_NIMH6 (Prius modules)">
      <String start="ocv_nimh_module.csv"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="i_batt" valueReference="20" causality="input" variability="continuous"
      description="Demanded battery current, positive = discharge (the load's current, e.g. the electric machine's)">
      <Real start="0" unit="A"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="i_aux" valueReference="21" causality="input" variability="continuous"
      description="A second demanded current, added to i_batt (positive = discharge): e.g. the series generator's, so that two machines can share the pack without a summing block">
      <Real start="0" unit="A"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="SOC" valueReference="30" causality="output" variability="continuous"
      description="State of charge (eq. 2.17)">
      <Real/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="u_terminal" valueReference="31" causality="output" variability="continuous"
      description="Terminal voltage of the pack: n_modules (f(SOC) - R i)">
      <Real unit="V"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="u_ocv" valueReference="32" causality="output" variability="continuous"
      description="Open-circuit voltage of the pack: n_modules f(SOC)">
      <Real unit="V"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="i_actual" valueReference="33" causality="output" variability="continuous"
      description="Current the pack lets flow after the BMS limits, positive = discharge">
      <Real unit="A"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="p_terminal" valueReference="34" causality="output" variability="continuous"
      description="Electrical power at the terminals, u_terminal i_actual, positive = delivered">
      <Real unit="W"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="p_loss" valueReference="35" causality="output" variability="continuous"
      description="Power dissipated in the internal resistance">
      <Real unit="W"/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="i_discharge_available" valueReference="36" causality="output" variability="continuous"
      description="Discharge current the BMS allows now (0 at SOC_min)">
      <Real unit="A"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="i_charge_available" valueReference="37" causality="output" variability="continuous"
      description="Charge current the BMS allows now, a positive number (0 at SOC_max)">
      <Real unit="A"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="limit_active" valueReference="38" causality="output" variability="discrete"
      description="True when the current that flows differs from the demanded one (a current or SOC limit of the BMS)">
      <Boolean/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="E_terminal" valueReference="39" causality="output" variability="continuous"
      description="Energy delivered at the terminals since the start, negative when net charged">
      <Real unit="J"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="E_loss" valueReference="40" causality="output" variability="continuous"
      description="Energy dissipated in the internal resistance since the start">
      <Real unit="J"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="r_internal" valueReference="41" causality="output" variability="continuous"
      description="Pack internal resistance for the present current (discharge or charge modules): the slope of u_terminal against the current, for a machine behind the pack to treat the pack as a Thevenin source over a step (ElectricMachine r_source)">
      <Real unit="Ohm"/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies="12 13"/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies="12 13"/>
      <Unknown index="18" dependencies="12 13"/>
      <Unknown index="19" dependencies="12 13"/>
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies="12 13"/>
      <Unknown index="23" dependencies=""/>
      <Unknown index="24" dependencies=""/>
      <Unknown index="25" dependencies="12 13"/>
    </Outputs>
    <InitialUnknowns>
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
      <Unknown index="24"/>
      <Unknown index="25"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
