<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="coupling_c" guid="{3b0f6d3e-4a8c-4d6e-9d31-6f2c1e0c7a51}"
  description="Endo AM coupling in C: tau_dis on theta8, theta9 from channel pressure (Sec. II-C)"
  generationTool="units/cfmu.py (hand-written C)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="coupling_c" canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false" canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="Pa"><BaseUnit kg="1" m="-1" s="-2"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Log messages with fmi2Error status."/>
    <Category name="logAll" description="Log all messages."/>
  </LogCategories>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="theta8" valueReference="0" description="wrist joint 8 angle [rad]" causality="input"><Real start="1.265289916918971" unit="rad"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="theta9" valueReference="1" description="wrist joint 9 angle [rad]" causality="input"><Real start="-1.401452821584536" unit="rad"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="p8" valueReference="2" description="channel gauge pressure at joint 8 (default P_2) [Pa]" causality="input"><Real start="0" unit="Pa"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="p9" valueReference="3" description="channel gauge pressure at joint 9 (default P_2) [Pa]" causality="input"><Real start="0" unit="Pa"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="R8" valueReference="4" description="fluid channel radius at joint 8 [m]" causality="parameter" variability="fixed"><Real start="0.00115" unit="m"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="L8" valueReference="5" description="bent fluid channel length at joint 8 [m]" causality="parameter" variability="fixed"><Real start="0.008" unit="m"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="R9" valueReference="6" description="fluid channel radius at joint 9 [m]" causality="parameter" variability="fixed"><Real start="0.00115" unit="m"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="L9" valueReference="7" description="bent fluid channel length at joint 9 [m]" causality="parameter" variability="fixed"><Real start="0.008" unit="m"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="tau_dis8" valueReference="8" description="disturbance torque on joint 8 (opposes the bend) [N.m]" causality="output" variability="continuous"><Real unit="N.m"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="tau_dis9" valueReference="9" description="disturbance torque on joint 9 (opposes the bend) [N.m]" causality="output" variability="continuous"><Real unit="N.m"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="9"/><Unknown index="10"/></Outputs>
    <InitialUnknowns><Unknown index="9"/><Unknown index="10"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
