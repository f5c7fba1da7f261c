<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Integrator"
  guid="{48907320-d417-8b75-6897-12100972da01}"
  description="Benchmark only (not packaged by build-fmu): a one-state integrator dx/dt = u on the project's FMI glue, to measure the glue's cost per FMU per step"
  author="hev-fmu developers"
  version="0.1.0"
  license="BSD-2-Clause"
  generationTool="fmi-glue 0.1.0 (from the model's Rust declaration)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="Integrator"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>

  <LogCategories>
    <Category name="logEvents" description="Events of the model (none)"/>
    <Category name="logStatusWarning" description="Messages of calls that return fmi2Warning"/>
    <Category name="logStatusDiscard" description="Messages of calls that return fmi2Discard"/>
    <Category name="logStatusError" description="Messages of calls that return fmi2Error (on by default)"/>
    <Category name="logStatusFatal" description="Messages of calls that return fmi2Fatal (on by default)"/>
    <Category name="logCalls" description="A trace of every FMI call"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="x0" valueReference="0" causality="parameter" variability="fixed"
      description="The state at the start">
      <Real start="0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"
      description="The rate of change of x, held over a step">
      <Real start="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="x" valueReference="2" causality="output" variability="continuous"
      description="The state, x(t) = x0 + integral of u (exact for u held over each step)">
      <Real/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
