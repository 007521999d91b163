<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="stopper" guid="{5d0c3f3e-8f2a-4c1e-9a57-2f6f7c1e5d01}"
  description="Test FMU in C: y = t; ends at t_end (asks to terminate) or discards the step past it"
  generationTool="fmukit/c_slave.py" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="stopper" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="y" valueReference="0" causality="output" variability="continuous" initial="calculated" description="the unit's own time [s]"><Real unit="s"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="t_end" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="where the unit ends [s]"><Real unit="s" start="0.5"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="discard" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="discard the step past t_end instead of asking to terminate"><Boolean start="false"/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="max_step" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="longest step taken (0: any); a longer one is discarded [s]"><Real unit="s" start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/></Outputs>
    <InitialUnknowns><Unknown index="1"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
