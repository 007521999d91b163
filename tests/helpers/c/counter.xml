<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="counter" guid="{5b1f7a20-3c1e-4d7a-9e55-c0c0a0c0a001}"
  description="Test FMU in C (master tests): Integer and Boolean outputs and inputs" generationTool="fmukit/c_slave.py"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="counter" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="1"><BaseUnit/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="count" valueReference="0" causality="output" variability="discrete" initial="calculated" description="steps done [1]"><Integer/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="odd" valueReference="1" causality="output" variability="discrete" initial="calculated" description="count is odd"><Boolean/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="ni" valueReference="2" causality="input" variability="discrete" description="Integer input"><Integer start="0"/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="bi" valueReference="3" causality="input" variability="discrete" description="Boolean input"><Boolean start="false"/></ScalarVariable>
    <!-- index 5 --><ScalarVariable name="echo" valueReference="4" causality="output" variability="continuous" initial="calculated" description="ni + 0.5 bi after the step [1]"><Real unit="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="2"/><Unknown index="5"/></Outputs>
    <InitialUnknowns><Unknown index="1"/><Unknown index="2"/><Unknown index="5"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
