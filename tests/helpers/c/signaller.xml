<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="signaller" guid="{8a1d6e52-3b7c-4f0e-b2a9-6c4d1e9f7a31}"
  description="Test FMU in C: y = t; the step starting at `at` sends SIGINT to its own process, then takes `seconds` of wall time"
  generationTool="fmukit/c_slave.py" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="signaller" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="100" stepSize="1"/>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="y" valueReference="0" causality="output" variability="continuous" initial="calculated" description="the unit's own time [s]"><Real unit="s"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="seconds" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="wall time of the signalling step after the signal [s]"><Real unit="s" start="0"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="at" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="start of the step that sends the signal [s]"><Real unit="s" start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/></Outputs>
    <InitialUnknowns><Unknown index="1"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
