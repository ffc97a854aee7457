<?xml version="1.0" encoding="UTF-8"?>
<!-- The FMI 3.0 test tank's model description; test/fmu_build.py fills in the
     @...@ fields (interfaces) for each variant. -->
<fmiModelDescription fmiVersion="3.0" modelName="tank"
    instantiationToken="{8c4e810f-3df3-4a00-8276-176fa3c9f003}"
    description="Klee and Allen's liquid tank with linear outflow"
    generationTool="dynsim_ros tests">
  @INTERFACES@
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m2"><BaseUnit m="2"/></Unit>
    <Unit name="m3/s"><BaseUnit m="3" s="-1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="s/m2"><BaseUnit m="-2" s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0"/>
  <ModelVariables>
    <Float64 name="time" valueReference="1000" causality="independent"
        variability="continuous"/>
    <Float64 name="level" valueReference="0" causality="output" variability="continuous"
        initial="calculated" unit="m" description="liquid level"/>
    <Float64 name="der(level)" valueReference="1" causality="local" variability="continuous"
        initial="calculated" unit="m/s" derivative="0"/>
    <Float64 name="inflow" valueReference="2" causality="input" variability="continuous"
        unit="m3/s" min="0" start="0" description="inflow F1"/>
    <Float64 name="outflow" valueReference="3" causality="output" variability="continuous"
        initial="calculated" unit="m3/s" description="outflow F0 = H / R"/>
    <Float64 name="spill" valueReference="4" causality="output" variability="continuous"
        initial="calculated" unit="m3/s" description="flow over the rim"/>
    <Float64 name="area" valueReference="5" causality="parameter" variability="tunable"
        unit="m2" start="0.9290304" description="cross-sectional area"/>
    <Float64 name="resistance" valueReference="6" causality="parameter" variability="tunable"
        unit="s/m2" min="1e-9" start="1291.669" description="outflow resistance R"/>
    <Float64 name="initial_level" valueReference="7" causality="parameter" variability="fixed"
        unit="m" min="0" start="1.2192" description="level at start"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="3" dependencies="0"/>
    <Output valueReference="4" dependencies=""/>
    <ContinuousStateDerivative valueReference="1" dependencies="0 2"/>
    <InitialUnknown valueReference="0" dependencies="7"/>
    <InitialUnknown valueReference="1" dependencies="2 5 6 7"/>
    <InitialUnknown valueReference="3" dependencies="6 7"/>
    <InitialUnknown valueReference="4" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
