<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="array" instantiationToken="{0f3a1c52-7d64-4a83-9c1e-d5b0f3a10002}"
  description="FMI 3.0 test FMU: the gain with an array output ys and a Binary output blob" generationTool="tests/helpers/c" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="fmi3_array" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true" canSerializeFMUState="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="u" valueReference="1" causality="input" variability="continuous" start="0"/>
    <Float64 name="k" valueReference="2" causality="parameter" variability="tunable" start="2"/>
    <Float64 name="y" valueReference="3" causality="output" variability="continuous"/>
    <Float64 name="ys" valueReference="10" causality="output" variability="continuous"><Dimension start="3"/></Float64>
    <Binary name="blob" valueReference="11" causality="output" variability="discrete"/>
    <Float32 name="uf" valueReference="4" causality="input" variability="continuous" start="0"/>
    <Float32 name="yf" valueReference="5" causality="output" variability="continuous"/>
    <Int8 name="ui" valueReference="6" causality="input" variability="discrete" start="0"/>
    <Int32 name="yi" valueReference="7" causality="output" variability="discrete"/>
    <Boolean name="ub" valueReference="8" causality="input" variability="discrete" start="false"/>
    <Boolean name="yb" valueReference="9" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3" dependencies="1 2"/>
    <Output valueReference="10"/>
    <Output valueReference="11"/>
    <Output valueReference="5" dependencies="4 2"/>
    <Output valueReference="7" dependencies="6"/>
    <Output valueReference="9" dependencies="8"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="9"/>
  </ModelStructure>
</fmiModelDescription>
