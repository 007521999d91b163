<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="integrator_degC" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f0dc}"
  description="Test FMU in C (master tests): the integrator as a temperature: x in degC (an offset unit), u in degC/s" generationTool="fmukit/c_slave.py"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="integrator_degC" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="degC"><BaseUnit K="1" offset="273.15"/></Unit>
    <Unit name="degC/s"><BaseUnit K="1" s="-1"/></Unit>
    <Unit name="1"><BaseUnit/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="heating rate [degC/s]"><Real unit="degC/s" start="0"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="calculated" description="temperature [degC]"><Real unit="degC"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="x0" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="initial value of x [degC]"><Real unit="degC" start="0"/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="k" valueReference="3" causality="parameter" variability="tunable" initial="exact" description="gain [1]"><Real unit="1" start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2"/></Outputs>
    <InitialUnknowns><Unknown index="2"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
