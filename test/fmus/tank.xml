<?xml version="1.0" encoding="UTF-8"?>
<!-- The test tank FMU's model description; test/fmu_build.py fills in the
     @...@ fields (interfaces, default experiment) for each variant. -->
<fmiModelDescription fmiVersion="2.0" modelName="tank" guid="@GUID@"
    description="Klee and Allen's liquid tank with linear outflow"
    generationTool="dynsim_ros tests" numberOfEventIndicators="@EVENT_INDICATORS@">
  @INTERFACES@
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m2"><BaseUnit m="2"/></Unit>
    <Unit name="m3/s"><BaseUnit m="3" s="-1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="s/m2"><BaseUnit m="-2" s="1"/></Unit>
  </UnitDefinitions>
  @DEFAULT_EXPERIMENT@
  <ModelVariables>
    <ScalarVariable name="@LEVEL@" valueReference="0" causality="output"
        variability="continuous" initial="calculated" description="liquid level">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="der(@LEVEL@)" valueReference="1" causality="local"
        variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="1"/>
    </ScalarVariable>
    <ScalarVariable name="@INFLOW@" valueReference="2" causality="input"
        variability="@INFLOW_VARIABILITY@" description="inflow F1">
      <@INFLOW_TYPE@ @INFLOW_ATTRIBUTES@ start="0"/>
    </ScalarVariable>
    <ScalarVariable name="outflow" valueReference="3" causality="output"
        variability="continuous" initial="calculated" description="outflow F0 = H / R">
      <Real unit="m3/s"/>
    </ScalarVariable>
    <ScalarVariable name="spill" valueReference="4" causality="output"
        variability="continuous" initial="calculated" description="flow over the rim">
      <Real unit="m3/s"/>
    </ScalarVariable>
    <ScalarVariable name="@AREA@" valueReference="5" causality="parameter"
        variability="tunable" initial="exact" description="cross-sectional area">
      <Real unit="m2" start="0.9290304"/>
    </ScalarVariable>
    <ScalarVariable name="resistance" valueReference="6" causality="parameter"
        variability="tunable" initial="exact" description="outflow resistance R">
      <Real unit="s/m2" min="1e-9" start="1291.669"/>
    </ScalarVariable>
    <ScalarVariable name="initial_level" valueReference="7" causality="parameter"
        variability="fixed" initial="exact" description="level at start">
      <Real unit="m" min="0" start="1.2192"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
      <Unknown index="4" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="5" dependencies="" dependenciesKind=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies="1 3" dependenciesKind="dependent dependent"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="1" dependencies="8" dependenciesKind="dependent"/>
      <Unknown index="2" dependencies="3 6 7 8" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="4" dependencies="7 8" dependenciesKind="dependent dependent"/>
      <Unknown index="5" dependencies="" dependenciesKind=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
