<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="ssp_adder" guid="{5a1c0e52-8f0b-4f35-9d3e-2b1f6e0a5a02}"
  description="Test FMU in C: y[1] = u[1] + u[2], y[2] = u[1] - u[2]" generationTool="fmukit/c_slave.py"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="ssp_adder" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="1"><BaseUnit/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="u[1]" valueReference="0" causality="input" variability="continuous" description="first summand"><Real unit="1" start="0"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="u[2]" valueReference="1" causality="input" variability="continuous" description="second summand"><Real unit="1" start="0"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="y[1]" valueReference="2" causality="output" variability="continuous" initial="calculated" description="u[1] + u[2]"><Real unit="1"/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="y[2]" valueReference="3" causality="output" variability="continuous" initial="calculated" description="u[1] - u[2]"><Real unit="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="3" dependencies="1 2"/><Unknown index="4" dependencies="1 2"/></Outputs>
    <InitialUnknowns><Unknown index="3"/><Unknown index="4"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
