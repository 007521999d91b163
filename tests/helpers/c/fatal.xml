<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="fatal" guid="{3e0f6c1d-9a52-4b7e-8d31-fa7a1f000001}"
  description="Test FMU in C: y = -u; fmi2Fatal from the step that would pass t_fatal; every call logged"
  generationTool="tests/helpers" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="fatal" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="input [m]"><Real unit="m" start="0"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated" description="-u after the step [m/s]"><Real unit="m/s"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="t_fatal" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="the step that would pass it returns fmi2Fatal [s]"><Real unit="s" start="0.25"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2"/></Outputs>
    <InitialUnknowns><Unknown index="2"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
