<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="euler_tol" guid="{5b1d7e4a-2c9f-4e61-8a37-0c6d9e2f7001}"
  description="Test FMU in C: x' = lambda x by explicit Euler, substep from the tolerance" generationTool="fmukit/c_slave.py"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="euler_tol" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="1"><BaseUnit/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1" tolerance="0.05"/>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="calculated" description="state [m]"><Real unit="m"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="lambda" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="rate [1/s]"><Real unit="1/s" start="-1"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="x0" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="x at the start [m]"><Real unit="m" start="1"/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="tol_used" valueReference="3" causality="output" variability="discrete" initial="calculated" description="tolerance given (-1: none)"><Real unit="1"/></ScalarVariable>
    <!-- index 5 --><ScalarVariable name="n_sub" valueReference="4" causality="output" variability="discrete" initial="calculated" description="Euler substeps in the last step"><Integer/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="4"/><Unknown index="5"/></Outputs>
    <InitialUnknowns><Unknown index="1"/><Unknown index="4"/><Unknown index="5"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
