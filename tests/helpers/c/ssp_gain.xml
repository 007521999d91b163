<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="ssp_gain" guid="{5a1c0e52-8f0b-4f35-9d3e-2b1f6e0a5a01}"
  description="Test FMU in C: y = k u" generationTool="fmukit/c_slave.py"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="ssp_gain" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="1"><BaseUnit/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="input"><Real unit="1" start="0"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated" description="k u"><Real unit="1"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="k" valueReference="2" causality="parameter" variability="tunable" initial="exact" description="gain"><Real unit="1" start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2" dependencies="1"/></Outputs>
    <InitialUnknowns><Unknown index="2"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
