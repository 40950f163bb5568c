<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Mass1D"
    guid="{6f3c1a52-9d0e-4b8e-a7f1-1d2c3b4a5e01}"
    description="Point mass on a line with a force input; exact motion under the force held over a step"
    generationTool="hand-written C (a stand-in for a foreign tool)" variableNamingConvention="structured"
    numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Mass1D" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="false">
    <SourceFiles>
      <File name="mass.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="m" valueReference="0" causality="parameter" variability="fixed" initial="exact">
      <Real start="1" unit="kg"/>
    </ScalarVariable>
    <ScalarVariable name="x0" valueReference="1" causality="parameter" variability="fixed" initial="exact">
      <Real start="1" unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="v0" valueReference="2" causality="parameter" variability="fixed" initial="exact">
      <Real start="0" unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="F" valueReference="3" causality="input" variability="continuous">
      <Real start="0" unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="4" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="v" valueReference="5" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="a" valueReference="6" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies="4"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5" dependencies="2"/>
      <Unknown index="6" dependencies="3"/>
      <Unknown index="7" dependencies="1 4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
