<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="slow" guid="{5d0c3f3e-8f2a-4c1e-9a57-2f6f7c1e5d02}"
  description="Test FMU in C: y = t; every step from slow_from on takes `seconds` of wall time; the step at signal_at sends SIGINT"
  generationTool="fmukit/c_slave.py" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="slow" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="100" stepSize="1"/>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="y" valueReference="0" causality="output" variability="continuous" initial="calculated" description="the unit's own time [s]"><Real unit="s"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="seconds" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="wall time of one step [s]"><Real unit="s" start="0"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="slow_from" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="steps starting at or after this time are slow [s]"><Real unit="s" start="0"/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="signal_at" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="the step starting at this time sends SIGINT to its own process first; negative: none [s]"><Real unit="s" start="-1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/></Outputs>
    <InitialUnknowns><Unknown index="1"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
