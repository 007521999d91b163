<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="ssp_lag" guid="{5a1c0e52-8f0b-4f35-9d3e-2b1f6e0a5a03}"
  description="Test FMU in C: first-order lag T x' = u - x, exact for u held over a step" generationTool="fmukit/c_slave.py"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="ssp_lag" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="1"><BaseUnit/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="input"><Real unit="1" start="0"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="calculated" description="lagged value"><Real unit="1"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="x0" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="initial value of x"><Real unit="1" start="0"/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="T" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="time constant [s]"><Real unit="s" start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2" dependencies=""/></Outputs>
    <InitialUnknowns><Unknown index="2"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
