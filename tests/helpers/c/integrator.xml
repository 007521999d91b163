<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="integrator" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
  description="Test FMU in C: x' = k u, exact for u held over a step" generationTool="fmukit/c_slave.py"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="integrator" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="1"><BaseUnit/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="rate input [m/s]"><Real unit="m/s" start="0"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="calculated" description="integrated value [m]"><Real unit="m"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="x0" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="initial value of x [m]"><Real unit="m" start="0"/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="k" valueReference="3" causality="parameter" variability="tunable" initial="exact" description="gain [1]"><Real unit="1" start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2"/></Outputs>
    <InitialUnknowns><Unknown index="2"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
