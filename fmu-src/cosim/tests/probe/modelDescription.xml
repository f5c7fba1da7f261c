<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Probe" guid="{6b1e0f3c-6d0a-4c39-9a57-probe0000001}"
    description="A test FMU of cosim: every variable type, and an early end by fmi2Discard" generationTool="hand" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Probe" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Mode">
      <Enumeration>
        <Item name="low" value="1"/>
        <Item name="mid" value="2"/>
        <Item name="high" value="3"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="input" variability="continuous" description="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated" description="gain * x + time"><Real/></ScalarVariable>
    <ScalarVariable name="gain" valueReference="2" causality="parameter" variability="fixed" description="gain"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="stop_at" valueReference="3" causality="parameter" variability="fixed" description="the time the FMU ends the simulation at"><Real start="1e300" unit="s"/></ScalarVariable>
    <ScalarVariable name="time_s" valueReference="4" causality="output" variability="continuous" initial="calculated" description="the FMU's time"><Real unit="s"/></ScalarVariable>
    <ScalarVariable name="count" valueReference="10" causality="parameter" variability="fixed" description="added to i_in"><Integer start="1"/></ScalarVariable>
    <ScalarVariable name="i_in" valueReference="11" causality="input" variability="discrete" description="input"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="i_out" valueReference="12" causality="output" variability="discrete" initial="calculated" description="count + i_in"><Integer/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="13" causality="parameter" variability="fixed" description="mode"><Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <ScalarVariable name="e_out" valueReference="14" causality="output" variability="discrete" initial="calculated" description="mode"><Enumeration declaredType="Mode"/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="15" causality="output" variability="discrete" initial="calculated" description="completed steps"><Integer/></ScalarVariable>
    <ScalarVariable name="flag" valueReference="20" causality="parameter" variability="fixed" description="flag"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="b_in" valueReference="21" causality="input" variability="discrete" description="input"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="b_out" valueReference="22" causality="output" variability="discrete" initial="calculated" description="flag xor b_in"><Boolean/></ScalarVariable>
    <ScalarVariable name="label" valueReference="30" causality="parameter" variability="fixed" description="label"><String start="probe"/></ScalarVariable>
    <ScalarVariable name="s_in" valueReference="31" causality="input" variability="discrete" description="input"><String start=""/></ScalarVariable>
    <ScalarVariable name="s_out" valueReference="32" causality="output" variability="discrete" initial="calculated" description="label:s_in"><String/></ScalarVariable>
    <ScalarVariable name="partial" valueReference="23" causality="parameter" variability="fixed" description="a discarded step ends at stop_at (fmi2LastSuccessfulTime) instead of its start"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="x_d" valueReference="5" causality="input" variability="discrete" description="a discrete Real input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="ix" valueReference="6" causality="output" variability="continuous" initial="calculated" description="integral of x as held over each step"><Real/></ScalarVariable>
    <ScalarVariable name="ix_d" valueReference="7" causality="output" variability="continuous" initial="calculated" description="integral of x_d as held over each step"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="8" dependencies="7" dependenciesKind="dependent"/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="14" dependencies="13" dependenciesKind="dependent"/>
      <Unknown index="17" dependencies="16" dependenciesKind="dependent"/>
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2"/>
      <Unknown index="5"/>
      <Unknown index="8"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="14"/>
      <Unknown index="17"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
