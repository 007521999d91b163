<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="dahlquist" instantiationToken="{0f3a1c52-7d64-4a83-9c1e-d5b0f3a10001}"
  description="FMI 3.0 test FMU: x' = lambda x by explicit Euler, substep from the tolerance" generationTool="tests/helpers/c"
  variableNamingConvention="flat">
  <CoSimulation modelIdentifier="fmi3_dahlquist" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true" canSerializeFMUState="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <Float64Type name="Position" quantity="Length" unit="m"/>
    <Float32Type name="Position32" quantity="Length" unit="m"/>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" tolerance="0.05" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous" declaredType="Position" description="state"/>
    <Float64 name="lambda" valueReference="2" causality="parameter" variability="fixed" unit="1/s" start="-1" description="rate"/>
    <Float64 name="x0" valueReference="3" causality="parameter" variability="fixed" declaredType="Position" start="1" description="x at the start"/>
    <Float32 name="x32" valueReference="4" causality="output" variability="continuous" declaredType="Position32" description="x as Float32"/>
    <Int32 name="n_steps" valueReference="5" causality="output" variability="discrete" description="communication steps taken"/>
    <Int32 name="n_sub" valueReference="6" causality="output" variability="discrete" description="Euler substeps in the last step"/>
    <Float64 name="tol_used" valueReference="7" causality="output" variability="discrete" description="tolerance given at initialisation (-1: none)"/>
    <Int64 name="substeps" valueReference="8" causality="output" variability="discrete" description="Euler substeps in all"/>
    <Boolean name="decayed" valueReference="9" causality="output" variability="discrete" description="|x| below half of |x0|"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
    <Output valueReference="4"/>
    <Output valueReference="5"/>
    <Output valueReference="6"/>
    <Output valueReference="7"/>
    <Output valueReference="8"/>
    <Output valueReference="9"/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="9"/>
  </ModelStructure>
</fmiModelDescription>
