<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="ConeCrusher"
  instantiationToken="{5b0f3c8e-7d41-4c2a-9e36-0c1f6a2d8b17}"
  description="Cone crusher simulated with the discrete element method: rocks are bonded Voronoi-cell clusters that break by the bond law. Inputs set the machine; outputs are averaged over the last whole eccentric revolution."
  version="0.1.0"
  generationTool="conecrusher (build.rs reads this file for the value-reference table)"
  license="MIT"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="ConeCrusher"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    hasEventMode="false"
    providesIntermediateUpdate="false"
    canReturnEarlyAfterIntermediateUpdate="false"/>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="mm"><BaseUnit m="1" factor="0.001"/></Unit>
    <Unit name="rpm"><BaseUnit s="-1" rad="1" factor="0.10471975511965977"/></Unit>
    <Unit name="t/h"><BaseUnit kg="1" s="-1" factor="0.2777777777777778"/></Unit>
    <Unit name="kW"><BaseUnit kg="1" m="2" s="-3" factor="1000"/></Unit>
    <Unit name="MPa"><BaseUnit kg="1" m="-1" s="-2" factor="1000000"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kN"><BaseUnit kg="1" m="1" s="-2" factor="1000"/></Unit>
  </UnitDefinitions>

  <TypeDefinitions>
    <Float64Type name="Time" quantity="Time" unit="s"/>
    <Float64Type name="Length" quantity="Length" unit="mm"/>
    <Float64Type name="RotationalSpeed" quantity="AngularVelocity" unit="rpm"/>
    <Float64Type name="MassFlowRate" quantity="MassFlowRate" unit="t/h"/>
    <Float64Type name="Power" quantity="Power" unit="kW"/>
    <Float64Type name="Pressure" quantity="Pressure" unit="MPa"/>
    <Float64Type name="Mass" quantity="Mass" unit="kg"/>
    <Float64Type name="Force" quantity="Force" unit="kN"/>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logStatusWarning" description="Warnings: a choked feed, a hydraulic relief"/>
    <Category name="logStatusError" description="Errors: a bad input, a call in the wrong state, a scene that does not load"/>
    <Category name="logStatusFatal" description="Fatal errors: a failure inside the simulation"/>
    <Category name="logEvents" description="Lifecycle: scene loaded, initialization, state saved and restored"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>

  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" declaredType="Time" description="Simulated time"/>

    <Float64 name="css" valueReference="1" causality="input" variability="continuous" declaredType="Length" start="7" min="0" description="Closed-side setting; checked against the travel of the scene's mantle"/>
    <Float64 name="eccentricSpeed" valueReference="2" causality="input" variability="continuous" declaredType="RotationalSpeed" start="600" min="0" max="3000" description="Eccentric speed"/>
    <Float64 name="feedRate" valueReference="3" causality="input" variability="continuous" declaredType="MassFlowRate" start="0.1" min="0" max="100000" description="Feed rate"/>
    <Float64 name="feedPsd" valueReference="4" causality="input" variability="continuous" start="0 0 0 0 0 0 0 0 0 0" min="0" max="1" description="Cumulative passing fraction of the feed at each of sieveSizes (non-decreasing, the last 1), from the next rock on; all zeros (the start): the scene's own feed. Feed finer than the scene's smallest simulated rock bypasses the chamber into the product">
      <Dimension start="10"/>
    </Float64>

    <Float64 name="power" valueReference="10" causality="output" variability="continuous" declaredType="Power" description="Motor power draw: power at the mantle over the drive efficiency plus the no-load power"/>
    <Float64 name="pressure" valueReference="11" causality="output" variability="continuous" declaredType="Pressure" description="Hydrostatic pressure under the main shaft"/>
    <Float64 name="throughput" valueReference="12" causality="output" variability="continuous" declaredType="MassFlowRate" description="Product discharged per hour"/>
    <Float64 name="p80" valueReference="13" causality="output" variability="continuous" declaredType="Length" description="80 % passing size of the product (0 without product)"/>
    <Float64 name="holdup" valueReference="14" causality="output" variability="continuous" declaredType="Mass" description="Rock mass in the chamber at the end of the step"/>
    <Float64 name="psd" valueReference="15" causality="output" variability="continuous" description="Cumulative passing fraction of the product discharged over the last whole revolution at each of sieveSizes">
      <Dimension start="10"/>
    </Float64>
    <Boolean name="choked" valueReference="16" causality="output" variability="discrete" description="The feed found no room for longer than the scene's choke time"/>
    <Float64 name="mantlePower" valueReference="17" causality="output" variability="continuous" declaredType="Power" description="Power the mantle puts into the rock, the sum of F.v over its contacts (power less the drive's losses and the no-load power)"/>
    <Float64 name="crushingForce" valueReference="18" causality="output" variability="continuous" declaredType="Force" description="Crushing force: the mantle's contact forces along its surface normal, summed"/>

    <Float64 name="productMass" valueReference="30" causality="output" variability="continuous" declaredType="Mass" description="Product discharged since the start, the bypassed feed with it"/>
    <Float64 name="productPassingMass" valueReference="31" causality="output" variability="continuous" declaredType="Mass" description="Product discharged since the start that passes each of sieveSizes (differences between two communication points route a step's product by size)">
      <Dimension start="10"/>
    </Float64>
    <Float64 name="feedQueued" valueReference="32" causality="output" variability="continuous" declaredType="Mass" description="Feed taken in at feedRate and not yet in the chamber or the product: feedRate integrated over the steps = productMass + holdup + feedQueued + lostMass"/>
    <Float64 name="lostMass" valueReference="33" causality="output" variability="continuous" declaredType="Mass" description="Rock that left the machine other than by the outlet since the start (0 in the shipped scenes; a true escape)"/>

    <Float64 name="sieveSizes" valueReference="20" causality="parameter" variability="fixed" declaredType="Length" start="1 1.4 2 2.8 4 5.6 8 11.2 16 22.4" min="0" description="Sieve apertures of psd, productPassingMass and feedPsd, increasing; the largest must reach the scene's feed top size">
      <Dimension start="10"/>
    </Float64>
    <String name="scene" valueReference="21" causality="parameter" variability="fixed" description="Scene file (JSON): a path, absolute or relative to the FMU's resources folder">
      <Start value="lab-crusher.json"/>
    </String>
    <UInt64 name="seed" valueReference="22" causality="parameter" variability="fixed" start="0" description="Seed of every random choice (0: the scene's seed)"/>
    <String name="fidelityPreset" valueReference="27" causality="parameter" variability="fixed" description="One of the scene's fidelity presets (the shipped scenes: coarse, medium, fine), setting cells per rock, softened-rock factor and time-step safety; cellsPerRock and timeStepSafety, when not 0, override it (empty: the scene's fidelity)">
      <Start value=""/>
    </String>
    <Int32 name="cellsPerRock" valueReference="23" causality="parameter" variability="fixed" start="0" min="0" max="2000" description="Voronoi cells per feed rock (0: the scene's)"/>
    <Float64 name="timeStepSafety" valueReference="24" causality="parameter" variability="fixed" start="0" min="0" max="0.9" description="Time step as a fraction of the critical one (0: the scene's)"/>
    <String name="bondLaw" valueReference="25" causality="parameter" variability="fixed" description="Bond law: brittle, linear-softening, sda-linear, sda-exponential or viscoplastic (empty: the scene's)">
      <Start value=""/>
    </String>
    <String name="fidelity" valueReference="28" causality="parameter" variability="fixed" description="dem (the DEM crusher, default) or surrogate (the reduced-order crusher of calibration, fitted to the scene's DEM runs: an hour of plant time in milliseconds; an input outside its calibrated range is a warning)">
      <Start value="dem"/>
    </String>
    <String name="calibration" valueReference="29" causality="parameter" variability="fixed" description="Calibration file of fidelity surrogate (conecrusher calibrate-surrogate): a path, absolute or relative to the resources folder (empty: the scene's NAME.calibration.json)">
      <Start value=""/>
    </String>
    <String name="backend" valueReference="26" causality="parameter" variability="fixed" description="Engine backend: cpu (the CPU reference engine, f64), gpu (the device, falling back to the CPU with a logged reason where no adapter opens or its step does not cover the scene) or auto (a hardware GPU for scenes of 20,000 cells or more, counted as the chamber holds them when full; the CPU otherwise)">
      <Start value="auto"/>
    </String>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="10"/>
    <Output valueReference="11"/>
    <Output valueReference="12"/>
    <Output valueReference="13"/>
    <Output valueReference="14"/>
    <Output valueReference="15"/>
    <Output valueReference="16"/>
    <Output valueReference="17"/>
    <Output valueReference="18"/>
    <Output valueReference="30"/>
    <Output valueReference="31"/>
    <Output valueReference="32"/>
    <Output valueReference="33"/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="11"/>
    <InitialUnknown valueReference="12"/>
    <InitialUnknown valueReference="13"/>
    <InitialUnknown valueReference="14"/>
    <InitialUnknown valueReference="15"/>
    <InitialUnknown valueReference="16"/>
    <InitialUnknown valueReference="17"/>
    <InitialUnknown valueReference="18"/>
    <InitialUnknown valueReference="30"/>
    <InitialUnknown valueReference="31"/>
    <InitialUnknown valueReference="32"/>
    <InitialUnknown valueReference="33"/>
  </ModelStructure>
</fmiModelDescription>
