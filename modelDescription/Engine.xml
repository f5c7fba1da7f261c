<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Engine"
  guid="{d511f5a3-12be-b674-1f54-d3ba58d3ac67}"
  description="Spark-ignition engine of the thesis (section 2.3.2): mean value engine model with isothermal intake manifold (eqs. 2.4-2.5), isentropic throttle flow, fuel film and closed lambda loop (eqs. 2.6-2.7), and torque from indicated gross, pumping and friction work with the FMEP model (eqs. 2.8-2.13); a 12 V pinion starter for engine starts (an extension: the thesis has no engine start)"
  author="hev-fmu developers"
  version="0.1.0"
  license="BSD-2-Clause"
  generationTool="fmi-glue 0.1.0 (from the model's Rust declaration)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="Engine"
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
    <Unit name="L"><BaseUnit m="3" factor="0.001"/></Unit>
    <Unit name="J/kg"><BaseUnit m="2" s="-2"/></Unit>
    <Unit name="kg/L"><BaseUnit kg="1" m="-3" factor="1000"/></Unit>
    <Unit name="K"><BaseUnit K="1"/></Unit>
    <Unit name="Pa"><BaseUnit kg="1" m="-1" s="-2"/></Unit>
    <Unit name="J/(kg.K)"><BaseUnit m="2" s="-2" K="-1"/></Unit>
    <Unit name="cm2/L"><BaseUnit m="-1" factor="0.1"/></Unit>
    <Unit name="rpm"><BaseUnit s="-1" rad="1" factor="0.10471975511965977"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="cm2"><BaseUnit m="2" factor="0.0001"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="kg/s"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="L/s"><BaseUnit m="3" s="-1" factor="0.001"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m/L"><BaseUnit kg="1" m="-1" s="-2" factor="1000"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Events of the model: the engine starting or stopping to run (switched on/off, speed crossing N_min), the starter engaging and disengaging, a negative speed input"/>
    <Category name="logStatusWarning" description="Messages of calls that return fmi2Warning"/>
    <Category name="logStatusDiscard" description="Messages of calls that return fmi2Discard"/>
    <Category name="logStatusError" description="Messages of calls that return fmi2Error (on by default)"/>
    <Category name="logStatusFatal" description="Messages of calls that return fmi2Fatal (on by default)"/>
    <Category name="logCalls" description="A trace of every FMI call"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="V_d" valueReference="0" causality="parameter" variability="fixed"
      description="Displacement V_d (eqs. 2.4, 2.9, 2.11, 2.13). 1.15 L: the thesis's hybrids (2.3.2, 3.3); 2.3 L for the conventional reference car (3.2). Bore, stroke, manifold volume and throttle area scale with it">
      <Real start="1.15" unit="L" min="0.05" max="10"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="n_cyl" valueReference="1" causality="parameter" variability="fixed"
      description="Number of cylinders (for the bore and stroke, eq. 2.12). 4: as the Prius 1NZ-FXE">
      <Integer start="4" min="1" max="16"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="bore_stroke_ratio" valueReference="2" causality="parameter" variability="fixed"
      description="Bore / stroke; with V_d and n_cyl it gives the bore B (eq. 2.12) and the stroke (mean piston speed). 0.885 = 75 mm / 84.7 mm of the Prius 1NZ-FXE (engine data sheet)">
      <Real start="0.885" min="0.5" max="2"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="r_c" valueReference="3" causality="parameter" variability="fixed"
      description="Compression ratio r_c (eq. 2.10). 13.0: Prius 1NZ-FXE data sheet (engine data sheets give 10-13); the model has no Atkinson cycle, so it is an Otto engine with this ratio">
      <Real start="13" min="6" max="20"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="eta_ig_ch" valueReference="4" causality="parameter" variability="fixed"
      description="Indicated-efficiency factor eta_ig,ch (eq. 2.10). 0.677: a Linkoping mean value engine model (Eriksson and Nielsen, range 0.65-0.70)">
      <Real start="0.677" min="0.3" max="0.9"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="gamma_cyl" valueReference="5" causality="parameter" variability="fixed"
      description="In-cylinder specific heat ratio gamma (eq. 2.10). 1.3: textbook value">
      <Real start="1.3" min="1.1" max="1.5"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="q_HV" valueReference="6" causality="parameter" variability="fixed"
      description="Fuel heating value q_HV (eq. 2.10). 44 MJ/kg: gasoline, textbook value">
      <Real start="44000000" unit="J/kg" min="10000000" max="150000000"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="AF_s" valueReference="7" causality="parameter" variability="fixed"
      description="Stoichiometric air/fuel ratio AF_s (eq. 2.7). 14.7: gasoline, textbook value">
      <Real start="14.7" min="5" max="40"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="rho_fuel" valueReference="8" causality="parameter" variability="fixed"
      description="Fuel density, for fuel_volume. 0.74 kg/L: gasoline, textbook range 0.72-0.75">
      <Real start="0.74" unit="kg/L" min="0.5" max="1.2"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="V_i_rel" valueReference="9" causality="parameter" variability="fixed"
      description="Intake manifold volume relative to the displacement, V_i / V_d (eq. 2.5). 1.2: mean value engine models use 1.0-1.5 V_d">
      <Real start="1.2" min="0.1" max="10"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="T_im" valueReference="10" causality="parameter" variability="fixed"
      description="Intake manifold temperature T_i (eqs. 2.4, 2.5; isothermal manifold). 300 K: close to ambient, as in the isothermal model of Eriksson and Nielsen">
      <Real start="300" unit="K" min="200" max="500"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="p_amb" valueReference="11" causality="parameter" variability="fixed"
      description="Ambient pressure upstream of the throttle. 101325 Pa: standard atmosphere">
      <Real start="101325" unit="Pa" min="50000" max="120000"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="T_amb" valueReference="12" causality="parameter" variability="fixed"
      description="Ambient temperature upstream of the throttle. 298.15 K: standard conditions (25 C)">
      <Real start="298.15" unit="K" min="200" max="350"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="p_em" valueReference="13" causality="parameter" variability="fixed"
      description="Exhaust manifold pressure p_em (eq. 2.9). Ambient: the thesis gives no exhaust model; a naturally aspirated engine's exhaust back pressure is close to ambient">
      <Real start="101325" unit="Pa" min="50000" max="300000"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="R_air" valueReference="14" causality="parameter" variability="fixed"
      description="Gas constant of air R (eqs. 2.4, 2.5, throttle). 287 J/(kg K): textbook value">
      <Real start="287" unit="J/(kg.K)" min="250" max="320"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="gamma_air" valueReference="15" causality="parameter" variability="fixed"
      description="Specific heat ratio of the air through the throttle (isentropic restriction flow). 1.4: textbook value for air">
      <Real start="1.4" min="1.2" max="1.5"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="A_th_per_litre" valueReference="16" causality="parameter" variability="fixed"
      description="Effective throttle area at full opening (discharge coefficient times geometric area) per litre of displacement. 8 cm2/L: 9.2 cm2 at 1.15 L (a 38 mm plate at a discharge coefficient of 0.8), enough that p_im stays above 0.98 p_amb at full load; chosen, no source">
      <Real start="8" unit="cm2/L" min="0.5" max="50"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="A_leak_rel" valueReference="17" causality="parameter" variability="fixed"
      description="Leakage (idle air) area at S_ice = 0, relative to the full opening. 0.0045: sized so that at S_ice = 0 the engine's own torque is zero at 800 rpm (it would idle there unloaded); chosen by that rule">
      <Real start="0.0045" min="0" max="0.5"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="eta_vol_max" valueReference="18" causality="parameter" variability="fixed"
      description="Peak volumetric efficiency (eq. 2.4): eta_vol = eta_vol_max - eta_vol_drop x^2, x = (N - N_vol_peak)/N_vol_peak limited to at most 1.5; 2.25 eta_vol_drop must stay below eta_vol_max. 0.92: mean value engine models give 0.8-0.93">
      <Real start="0.92" min="0.5" max="1.1"/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="N_vol_peak" valueReference="19" causality="parameter" variability="fixed"
      description="Speed of the peak volumetric efficiency (eq. 2.4). 4000 rpm: chosen, a naturally aspirated engine's tuned intake">
      <Real start="4000" unit="rpm" min="500" max="10000"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="eta_vol_drop" valueReference="20" causality="parameter" variability="fixed"
      description="Fall of eta_vol from its peak at N = 0 and 2 N_vol_peak (eq. 2.4). 0.16: eta_vol 0.83 at 1000 rpm, 0.88 at 6000 rpm, inside the 0.8-0.93 of mean value engine models">
      <Real start="0.16" min="0" max="0.5"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="chi" valueReference="21" causality="parameter" variability="fixed"
      description="Fraction of the injected fuel deposited on the wall chi (eq. 2.6). 0.3: Aquino's wall-wetting model gives 0.2-0.4">
      <Real start="0.3" min="0" max="0.95"/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="tau_fp" valueReference="22" causality="parameter" variability="fixed"
      description="Fuel puddle evaporation time constant tau_fp (eq. 2.6). 0.25 s: Aquino's wall-wetting model gives 0.1-0.5 s">
      <Real start="0.25" unit="s" min="0.01" max="5"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="k_lambda" valueReference="23" causality="parameter" variability="fixed"
      description="Integral gain of the lambda controller: d lambda_reg/dt = k_lambda (lambda_measured - 1) (eq. 2.7's lambda_reg). 2 /s: chosen, about 70 degrees phase margin with the sensor lag; 0 = open loop">
      <Real start="2" unit="1/s" min="0" max="50"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="tau_lambda_sensor" valueReference="24" causality="parameter" variability="fixed"
      description="Time constant of the lambda sensor (first order). 0.1 s: chosen, a heated wide-band sensor with transport delay">
      <Real start="0.1" unit="s" min="0.01" max="2"/></ScalarVariable>
    <!-- 26 --><ScalarVariable name="xi_aux" valueReference="25" causality="parameter" variability="fixed"
      description="Auxiliary load factor xi_aux of the FMEP model (eq. 2.12). 1: no auxiliaries">
      <Real start="1" min="0.5" max="3"/></ScalarVariable>
    <!-- 27 --><ScalarVariable name="Pi_bl" valueReference="26" causality="parameter" variability="fixed"
      description="Boost layout factor Pi_bl of the FMEP model (eq. 2.12). 1: naturally aspirated">
      <Real start="1" min="0.5" max="3"/></ScalarVariable>
    <!-- 28 --><ScalarVariable name="N_min" valueReference="27" causality="parameter" variability="fixed"
      description="Below this speed the engine cannot run: no injection, no combustion, running = false. 500 rpm: chosen, below the lowest stable idle of a car engine (idle at about 800 rpm is the controller's matter)">
      <Real start="500" unit="rpm" min="100" max="2000"/></ScalarVariable>
    <!-- 29 --><ScalarVariable name="N_drag_ramp" valueReference="28" causality="parameter" variability="fixed"
      description="Below this speed the drag (friction and pumping) torque of the non-running engine fades linearly to 0 at standstill, so that a stopped engine exerts no torque. 100 rpm: chosen (numerical, keeps the drag Lipschitz). Must not exceed N_min">
      <Real start="100" unit="rpm" min="1" max="1000"/></ScalarVariable>
    <!-- 30 --><ScalarVariable name="bore" valueReference="40" causality="calculatedParameter" variability="fixed"
      description="Bore B (eq. 2.12): (4 bore_stroke_ratio V_d / (pi n_cyl))^(1/3)">
      <Real unit="m"/></ScalarVariable>
    <!-- 31 --><ScalarVariable name="stroke" valueReference="41" causality="calculatedParameter" variability="fixed"
      description="Stroke: bore / bore_stroke_ratio (mean piston speed mps = 2 stroke N, eq. 2.12)">
      <Real unit="m"/></ScalarVariable>
    <!-- 32 --><ScalarVariable name="V_i" valueReference="42" causality="calculatedParameter" variability="fixed"
      description="Intake manifold volume V_i = V_i_rel V_d (eq. 2.5)">
      <Real unit="L"/></ScalarVariable>
    <!-- 33 --><ScalarVariable name="A_th_max" valueReference="43" causality="calculatedParameter" variability="fixed"
      description="Effective throttle area at full opening, A_th_per_litre V_d">
      <Real unit="cm2"/></ScalarVariable>
    <!-- 34 --><ScalarVariable name="S_ice" valueReference="50" causality="input" variability="continuous"
      description="Accelerator signal to the engine S_ice (eq. 2.1), 0 = throttle at its leakage area, 1 = fully open (effective throttle area linear in S_ice). Start: 0, as the Controller gives it at the start of the hybrids (the conventional car's SSP gives its idling value in its parameter set)">
      <Real start="0" min="0" max="1"/></ScalarVariable>
    <!-- 35 --><ScalarVariable name="omega_ice" valueReference="51" causality="input" variability="continuous"
      description="Engine (crankshaft) speed from the driveline; a negative speed is treated as 0 (a warning is logged). Start: 0, the engine at rest as the hybrids start (the conventional car's SSP gives its idle speed in its parameter set)">
      <Real start="0" unit="rad/s"/></ScalarVariable>
    <!-- 36 --><ScalarVariable name="engine_on" valueReference="52" causality="input" variability="discrete"
      description="Engine switched on (injection and ignition enabled). Off: no fuel, throttle at its leakage area, only the drag torque">
      <Boolean start="true"/></ScalarVariable>
    <!-- 37 --><ScalarVariable name="T_ice" valueReference="60" causality="output" variability="continuous"
      description="Torque the engine delivers to the driveline: the brake torque (eqs. 2.8-2.13; negative = drag: closed throttle, engine off) plus the starter's torque T_starter while it cranks">
      <Real unit="N.m"/></ScalarVariable>
    <!-- 38 --><ScalarVariable name="P_ice" valueReference="61" causality="output" variability="continuous"
      description="Brake power of the engine, (T_ice - T_starter) omega_ice: without the starter's power P_starter">
      <Real unit="W"/></ScalarVariable>
    <!-- 39 --><ScalarVariable name="m_dot_fuel" valueReference="62" causality="output" variability="continuous"
      description="Injected fuel flow m_fi (eq. 2.7): the flow out of the fuel tank; 0 unless running; never negative">
      <Real unit="kg/s"/></ScalarVariable>
    <!-- 40 --><ScalarVariable name="m_dot_fc" valueReference="63" causality="output" variability="continuous"
      description="Fuel flow into the cylinders m_fc (eq. 2.6): direct part plus evaporation from the puddle">
      <Real unit="kg/s"/></ScalarVariable>
    <!-- 41 --><ScalarVariable name="fuel_volume_flow" valueReference="64" causality="output" variability="continuous"
      description="Injected fuel volume flow, m_dot_fuel / rho_fuel (the psi of eq. 4.7, litres per second)">
      <Real unit="L/s"/></ScalarVariable>
    <!-- 42 --><ScalarVariable name="fuel_mass" valueReference="65" causality="output" variability="continuous"
      description="Fuel consumed (injected) since the start, the integral of m_dot_fuel">
      <Real unit="kg"/></ScalarVariable>
    <!-- 43 --><ScalarVariable name="fuel_volume" valueReference="66" causality="output" variability="continuous"
      description="Fuel consumed since the start, fuel_mass / rho_fuel (the Psi of eq. 4.5)">
      <Real unit="L"/></ScalarVariable>
    <!-- 44 --><ScalarVariable name="lambda" valueReference="67" causality="output" variability="continuous"
      description="In-cylinder air/fuel equivalence ratio lambda = m_ac / (AF_s m_fc); reported as at most 10 (also when no fuel reaches the cylinders)">
      <Real/></ScalarVariable>
    <!-- 45 --><ScalarVariable name="lambda_reg" valueReference="68" causality="output" variability="continuous"
      description="Correction factor lambda_reg of the injection (eq. 2.7), the state of the integral lambda controller; held while not running">
      <Real/></ScalarVariable>
    <!-- 46 --><ScalarVariable name="lambda_measured" valueReference="69" causality="output" variability="continuous"
      description="Lambda sensor reading (first-order lag of lambda); held while not running">
      <Real/></ScalarVariable>
    <!-- 47 --><ScalarVariable name="p_im" valueReference="70" causality="output" variability="continuous"
      description="Intake manifold pressure p_im (eq. 2.5)">
      <Real unit="Pa"/></ScalarVariable>
    <!-- 48 --><ScalarVariable name="m_dot_at" valueReference="71" causality="output" variability="continuous"
      description="Air flow past the throttle m_at (isentropic restriction flow)">
      <Real unit="kg/s"/></ScalarVariable>
    <!-- 49 --><ScalarVariable name="m_dot_ac" valueReference="72" causality="output" variability="continuous"
      description="Air flow into the cylinders m_ac (eq. 2.4)">
      <Real unit="kg/s"/></ScalarVariable>
    <!-- 50 --><ScalarVariable name="m_fp" valueReference="73" causality="output" variability="continuous"
      description="Fuel puddle mass m_fp (eq. 2.6)">
      <Real unit="kg"/></ScalarVariable>
    <!-- 51 --><ScalarVariable name="BMEP" valueReference="74" causality="output" variability="continuous"
      description="Brake mean effective pressure (eqs. 2.12, 2.13), solved in closed form">
      <Real unit="Pa"/></ScalarVariable>
    <!-- 52 --><ScalarVariable name="eta_brake" valueReference="75" causality="output" variability="continuous"
      description="Brake efficiency P_ice / (m_dot_fc q_HV) while running and delivering power, else 0 (the starter's power is not counted)">
      <Real/></ScalarVariable>
    <!-- 53 --><ScalarVariable name="E_ice" valueReference="76" causality="output" variability="continuous"
      description="Brake work delivered since the start, the integral of P_ice (without the starter's work E_starter)">
      <Real unit="J"/></ScalarVariable>
    <!-- 54 --><ScalarVariable name="running" valueReference="77" causality="output" variability="discrete"
      description="True when the engine burns fuel: engine_on and omega_ice at least N_min">
      <Boolean/></ScalarVariable>
    <!-- 55 --><ScalarVariable name="T_starter_per_litre" valueReference="29" causality="parameter" variability="fixed"
      description="Stall torque of the starter at the crankshaft per litre of displacement: T_starter_stall = T_starter_per_litre V_d (the drag it must overcome scales with V_d). 20 N.m/L: 23 N.m at 1.15 L, 46 N.m at 2.3 L; with omega_starter_free a peak power T_stall omega_free / 4 of 0.84 kW and 1.69 kW, the class of 12 V starters for these engines (0.8-1.4 kW at 1.0-1.6 L, up to about 2 kW at 2-2.5 L); at N_min it exceeds the drag against a full manifold vacuum (see the documentation). 0 = no starter">
      <Real start="20" unit="N.m/L" min="0" max="200"/></ScalarVariable>
    <!-- 56 --><ScalarVariable name="omega_starter_free" valueReference="30" causality="parameter" variability="fixed"
      description="Free (no-load) speed of the starter referred to the crankshaft: its torque falls linearly from the stall torque to 0 there (DC starter through its pinion ratio), and above it the overrunning clutch disengages. 146.6 rad/s = 1400 rpm: chosen above N_min (the model fires only at N_min = 500 rpm, a real engine at a cranking speed of 150-300 rpm)">
      <Real start="146.60765716752366" unit="rad/s" min="1" max="1000"/></ScalarVariable>
    <!-- 57 --><ScalarVariable name="T_starter_stall" valueReference="44" causality="calculatedParameter" variability="fixed"
      description="Stall torque of the starter at the crankshaft, T_starter_per_litre V_d">
      <Real unit="N.m"/></ScalarVariable>
    <!-- 58 --><ScalarVariable name="starter" valueReference="53" causality="input" variability="discrete"
      description="Starter switched on (its solenoid engaged). It cranks while omega_ice is below omega_starter_free; fuel and combustion still need engine_on and omega_ice at least N_min">
      <Boolean start="false"/></ScalarVariable>
    <!-- 59 --><ScalarVariable name="T_starter" valueReference="78" causality="output" variability="continuous"
      description="Starter torque at the crankshaft: T_starter_stall (1 - omega_ice / omega_starter_free) while cranking, else 0 (never negative); included in T_ice">
      <Real unit="N.m"/></ScalarVariable>
    <!-- 60 --><ScalarVariable name="P_starter" valueReference="79" causality="output" variability="continuous"
      description="Starter mechanical power at the crankshaft, T_starter omega_ice (its 12 V battery is outside the model)">
      <Real unit="W"/></ScalarVariable>
    <!-- 61 --><ScalarVariable name="E_starter" valueReference="80" causality="output" variability="continuous"
      description="Starter mechanical work at the crankshaft since the start, the integral of P_starter (not engine work: not in E_ice)">
      <Real unit="J"/></ScalarVariable>
    <!-- 62 --><ScalarVariable name="cranking" valueReference="81" causality="output" variability="discrete"
      description="True while the starter is engaged and drives: starter on and omega_ice below omega_starter_free">
      <Boolean/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="37" dependencies="35 36 58"/>
      <Unknown index="38" dependencies="35 36"/>
      <Unknown index="39" dependencies="35 36"/>
      <Unknown index="40" dependencies="35 36"/>
      <Unknown index="41" dependencies="35 36"/>
      <Unknown index="42" dependencies=""/>
      <Unknown index="43" dependencies=""/>
      <Unknown index="44" dependencies="35 36"/>
      <Unknown index="45" dependencies=""/>
      <Unknown index="46" dependencies=""/>
      <Unknown index="47" dependencies=""/>
      <Unknown index="48" dependencies="34 36"/>
      <Unknown index="49" dependencies="35"/>
      <Unknown index="50" dependencies=""/>
      <Unknown index="51" dependencies="35 36"/>
      <Unknown index="52" dependencies="35 36"/>
      <Unknown index="53" dependencies=""/>
      <Unknown index="54" dependencies="35 36"/>
      <Unknown index="59" dependencies="35 58"/>
      <Unknown index="60" dependencies="35 58"/>
      <Unknown index="61" dependencies=""/>
      <Unknown index="62" dependencies="35 58"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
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
      <Unknown index="57"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
      <Unknown index="61"/>
      <Unknown index="62"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
