<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="EventCounter"
    guid="{d41e8b20-5a7c-4c39-8f06-3e9b1a2c4d03}"
    description="Discrete counter and threshold detector with Integer, Boolean and String variables"
    generationTool="hand-written C (a stand-in for a foreign tool)" variableNamingConvention="flat"
    numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="EventCounter" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="true">
    <SourceFiles>
      <File name="event_counter.c"/>
    </SourceFiles>
  </CoSimulation>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="u" valueReference="0" causality="input" variability="continuous">
      <Real start="0"/>
    </ScalarVariable>
    <!-- 2 --><ScalarVariable name="threshold" valueReference="1" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.5"/>
    </ScalarVariable>
    <!-- 3 --><ScalarVariable name="gain" valueReference="2" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.25"/>
    </ScalarVariable>
    <!-- 4 --><ScalarVariable name="y" valueReference="3" causality="output" variability="discrete" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 5 --><ScalarVariable name="increment" valueReference="0" causality="input" variability="discrete">
      <Integer start="1"/>
    </ScalarVariable>
    <!-- 6 --><ScalarVariable name="start_count" valueReference="1" causality="parameter" variability="fixed" initial="exact">
      <Integer start="0"/>
    </ScalarVariable>
    <!-- 7 --><ScalarVariable name="count" valueReference="2" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <!-- 8 --><ScalarVariable name="crossings" valueReference="3" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <!-- 9 --><ScalarVariable name="enable" valueReference="0" causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- 10 --><ScalarVariable name="above" valueReference="1" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- 11 --><ScalarVariable name="odd" valueReference="2" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- 12 --><ScalarVariable name="direction" valueReference="0" causality="parameter" variability="fixed" initial="exact">
      <String start="up"/>
    </ScalarVariable>
    <!-- 13 --><ScalarVariable name="status" valueReference="1" causality="output" variability="discrete" initial="calculated">
      <String/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="10" dependencies="1"/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="13" dependencies="1"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4" dependencies="3 6"/>
      <Unknown index="7" dependencies="6"/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="10" dependencies="1 2"/>
      <Unknown index="11" dependencies="6"/>
      <Unknown index="13" dependencies="1 2"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
