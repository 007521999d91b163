<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="stopper" instantiationToken="{0f3a1c52-7d64-4a83-9c1e-d5b0f3a10003}"
  description="FMI 3.0 test FMU: y = t, asks to terminate at t_end" generationTool="tests/helpers/c" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="fmi3_stopper" canHandleVariableCommunicationStepSize="true" fixedInternalStepSize="0.05"
    canGetAndSetFMUState="true" canSerializeFMUState="true"/>
  <UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="y" valueReference="1" causality="output" variability="continuous" unit="s"/>
    <Float64 name="t_end" valueReference="2" causality="parameter" variability="fixed" unit="s" start="1e300"/>
    <Float64 name="max_step" valueReference="3" causality="parameter" variability="fixed" unit="s" start="0"/>
    <Float64 name="quit_step" valueReference="4" causality="parameter" variability="fixed" unit="s" start="0"
      description="a step longer than this (when > 0) is completed asking to terminate"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
    <InitialUnknown valueReference="1"/>
  </ModelStructure>
</fmiModelDescription>
