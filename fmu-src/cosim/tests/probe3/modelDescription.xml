<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Probe3" instantiationToken="{probe3-0001}"
  description="An FMI 3.0 test FMU of every scalar type: each output is its input moved by the steps taken"
  generationTool="hand-written (cosim tests)">
  <CoSimulation modelIdentifier="Probe3" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="false"/>
  <UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions>
  <TypeDefinitions>
    <EnumerationType name="Level"><Item name="low" value="1"/><Item name="mid" value="2"/><Item name="high" value="3"/></EnumerationType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Instantiation"/>
    <Category name="logStatusError" description="Errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"/>
    <Float32 name="f32_in" valueReference="1" causality="input" start="0.25"/>
    <Float32 name="f32_out" valueReference="2" causality="output" description="3 f32_in + time"/>
    <Float64 name="f64_in" valueReference="3" causality="input" start="1.5"/>
    <Float64 name="f64_out" valueReference="4" causality="output" description="gain f64_in + time"/>
    <Float64 name="gain" valueReference="5" causality="parameter" variability="fixed" start="2"/>
    <Int8 name="i8_in" valueReference="6" causality="input" start="-100"/>
    <Int8 name="i8_out" valueReference="7" causality="output"/>
    <UInt8 name="u8_in" valueReference="8" causality="input" start="200"/>
    <UInt8 name="u8_out" valueReference="9" causality="output"/>
    <Int16 name="i16_in" valueReference="10" causality="input" start="-30000"/>
    <Int16 name="i16_out" valueReference="11" causality="output"/>
    <UInt16 name="u16_in" valueReference="12" causality="input" start="60000"/>
    <UInt16 name="u16_out" valueReference="13" causality="output"/>
    <Int32 name="i32_in" valueReference="14" causality="input" start="-2000000000"/>
    <Int32 name="i32_out" valueReference="15" causality="output"/>
    <UInt32 name="u32_in" valueReference="16" causality="input" start="4000000000"/>
    <UInt32 name="u32_out" valueReference="17" causality="output"/>
    <Int64 name="i64_in" valueReference="18" causality="input" start="9007199254740993"/>
    <Int64 name="i64_out" valueReference="19" causality="output"/>
    <UInt64 name="u64_in" valueReference="20" causality="input" start="18446744073709551000"/>
    <UInt64 name="u64_out" valueReference="21" causality="output"/>
    <Boolean name="b_in" valueReference="22" causality="input" start="true"/>
    <Boolean name="b_out" valueReference="23" causality="output"/>
    <String name="s_in" valueReference="24" causality="input"><Start value="probe"/></String>
    <String name="s_out" valueReference="25" causality="output"/>
    <Binary name="bin_in" valueReference="26" causality="input"><Start value="00ff10"/></Binary>
    <Binary name="bin_out" valueReference="27" causality="output"/>
    <Enumeration name="e_in" valueReference="28" causality="input" declaredType="Level" start="2"/>
    <Enumeration name="e_out" valueReference="29" causality="output" declaredType="Level"/>
    <Float64 name="stop_at" valueReference="30" causality="parameter" variability="fixed" start="1e9" unit="s"/>
    <Int32 name="count" valueReference="31" causality="output" description="steps taken"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies="1"/>
    <Output valueReference="4" dependencies="3"/>
    <Output valueReference="7" dependencies="6"/>
    <Output valueReference="9" dependencies="8"/>
    <Output valueReference="11" dependencies="10"/>
    <Output valueReference="13" dependencies="12"/>
    <Output valueReference="15" dependencies="14"/>
    <Output valueReference="17" dependencies="16"/>
    <Output valueReference="19" dependencies="18"/>
    <Output valueReference="21" dependencies="20"/>
    <Output valueReference="23" dependencies="22"/>
    <Output valueReference="25" dependencies="24"/>
    <Output valueReference="27" dependencies="26"/>
    <Output valueReference="29" dependencies="28"/>
    <Output valueReference="31" dependencies=""/>
    <InitialUnknown valueReference="2" dependencies="1"/>
    <InitialUnknown valueReference="4" dependencies="3"/>
    <InitialUnknown valueReference="7" dependencies="6"/>
    <InitialUnknown valueReference="9" dependencies="8"/>
    <InitialUnknown valueReference="11" dependencies="10"/>
    <InitialUnknown valueReference="13" dependencies="12"/>
    <InitialUnknown valueReference="15" dependencies="14"/>
    <InitialUnknown valueReference="17" dependencies="16"/>
    <InitialUnknown valueReference="19" dependencies="18"/>
    <InitialUnknown valueReference="21" dependencies="20"/>
    <InitialUnknown valueReference="23" dependencies="22"/>
    <InitialUnknown valueReference="25" dependencies="24"/>
    <InitialUnknown valueReference="27" dependencies="26"/>
    <InitialUnknown valueReference="29" dependencies="28"/>
    <InitialUnknown valueReference="31" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
