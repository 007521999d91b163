<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="hold" guid="{5b1e7d2a-4c3f-4e8a-9d1b-7a2c00000001}"
  description="Benchmark FMU in C: y1 = u1, y2 = u2 after each step" generationTool="benchmarks"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="hold" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="u1" valueReference="0" causality="input" variability="continuous"><Real start="1"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="u2" valueReference="1" causality="input" variability="continuous"><Real start="2"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="y1" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="y2" valueReference="3" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="3" dependencies=""/><Unknown index="4" dependencies=""/></Outputs>
    <InitialUnknowns><Unknown index="3" dependencies="1"/><Unknown index="4" dependencies="2"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
