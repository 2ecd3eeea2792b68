<?xml version="1.0"?>
<!--
  morphwing MAVLink dialect: the common set plus the morph-state telemetry of
  the morphing-wing SITL vehicle and its simulator commands.

  Private ids: messages 25000-25099, commands 44000-44099 (nothing upstream
  uses these ranges). Released base fields are frozen (they enter CRC_EXTRA);
  new fields go after <extensions/> only.

  Used by build.rs (mavlink-bindgen) for the vehicle, and by Python clients
  through mavgen: write the XML set with the binary's dialect command (option
  write, into a folder DIR), then run mavgen.py on DIR/morphwing.xml with
  language Python3 and wire protocol 2.0 (see scripts/load_dialect.py).
  (No double hyphen may appear inside an XML comment: lxml, and so mavgen,
  refuse the file.)
-->
<mavlink>
  <include>common.xml</include>
  <version>1</version>
  <dialect>0</dialect>
  <enums>
    <enum name="MORPHWING_LIMIT">
      <description>The control that limits the guidance when a target lies outside the trim space.</description>
      <entry value="0" name="MORPHWING_LIMIT_NONE">
        <description>Not clamped.</description>
      </entry>
      <entry value="1" name="MORPHWING_LIMIT_THRUST">
        <description>Thrust at its limit.</description>
      </entry>
      <entry value="2" name="MORPHWING_LIMIT_ELEVATOR">
        <description>Elevator at its limit.</description>
      </entry>
      <entry value="3" name="MORPHWING_LIMIT_RUDDER">
        <description>Rudder at its limit.</description>
      </entry>
      <entry value="4" name="MORPHWING_LIMIT_INCIDENCE_SYM">
        <description>Symmetric wing incidence at its limit.</description>
      </entry>
      <entry value="5" name="MORPHWING_LIMIT_INCIDENCE_ASYM">
        <description>Asymmetric wing incidence at its limit.</description>
      </entry>
      <entry value="6" name="MORPHWING_LIMIT_DIHEDRAL">
        <description>Active wing dihedral at its limit.</description>
      </entry>
      <entry value="7" name="MORPHWING_LIMIT_SWEEP">
        <description>Active wing sweep at its limit.</description>
      </entry>
      <entry value="8" name="MORPHWING_LIMIT_BRANCH_FOLD">
        <description>The trim branch folds: no neighbouring trim state exists.</description>
      </entry>
      <entry value="9" name="MORPHWING_LIMIT_OTHER">
        <description>Another control is at its limit.</description>
      </entry>
    </enum>
    <enum name="MORPHWING_CONSTRAINT_SIDE">
      <description>Which wing carries the dihedral constraint.</description>
      <entry value="0" name="MORPHWING_CONSTRAINT_SIDE_INBOARD">
        <description>The inboard wing (towards the relative wind) is held at the constraint.</description>
      </entry>
      <entry value="1" name="MORPHWING_CONSTRAINT_SIDE_OUTBOARD">
        <description>The outboard wing is held at the constraint.</description>
      </entry>
      <entry value="2" name="MORPHWING_CONSTRAINT_SIDE_LEFT">
        <description>The left wing is held at the constraint whatever the sideslip (e.g. its dihedral failed).</description>
      </entry>
      <entry value="3" name="MORPHWING_CONSTRAINT_SIDE_RIGHT">
        <description>The right wing is held at the constraint whatever the sideslip.</description>
      </entry>
    </enum>
    <enum name="MORPHWING_MORPH_DOF">
      <description>The morph degree of freedom the active wing uses.</description>
      <entry value="0" name="MORPHWING_MORPH_DOF_DIHEDRAL">
        <description>Dihedral.</description>
      </entry>
      <entry value="1" name="MORPHWING_MORPH_DOF_SWEEP">
        <description>Sweep.</description>
      </entry>
    </enum>
    <enum name="MORPHWING_GUIDANCE_HEALTH">
      <description>State of the onboard trim guidance.</description>
      <entry value="0" name="MORPHWING_GUIDANCE_HEALTH_OK">
        <description>The last trim solve converged.</description>
      </entry>
      <entry value="1" name="MORPHWING_GUIDANCE_HEALTH_SOLVE_FAILED">
        <description>The last trim solve failed: the previous command is held.</description>
      </entry>
      <entry value="2" name="MORPHWING_GUIDANCE_HEALTH_TARGET_REJECTED">
        <description>The last attitude target was refused (not finite or not physical).</description>
      </entry>
      <entry value="3" name="MORPHWING_GUIDANCE_HEALTH_DIVERGED">
        <description>The simulation left controlled flight and was reset.</description>
      </entry>
    </enum>
    <enum name="MAV_CMD">
      <entry value="44000" name="MAV_CMD_MORPHWING_STEP" hasLocation="false" isDestination="false">
        <description>Lockstep: advance the simulation by a number of seconds, then answer with COMMAND_ACK. Refused (DENIED) unless the vehicle runs in lockstep.</description>
        <param index="1" label="Seconds" units="s" minValue="0">Simulation time to advance (rounded to whole guidance ticks).</param>
        <param index="2">Empty.</param>
        <param index="3">Empty.</param>
        <param index="4">Empty.</param>
        <param index="5">Empty.</param>
        <param index="6">Empty.</param>
        <param index="7">Empty.</param>
      </entry>
      <entry value="44001" name="MAV_CMD_MORPHWING_RESET" hasLocation="false" isDestination="false">
        <description>Restart the flight trimmed at a target (NaN keeps the serve default): state, position and guidance restart (simulation time goes on); mode becomes HOLD; the armed state is kept. The COMMAND_ACK (ACCEPTED) carries the simulation time of the reset in result_param2 (ms since boot, as time_boot_ms): telemetry stamped at or before it describes the flight before the reset.</description>
        <param index="1" label="Airspeed" units="m/s">Trim airspeed U.</param>
        <param index="2" label="Alpha" units="rad">Trim angle of attack.</param>
        <param index="3" label="Beta" units="rad">Trim sideslip.</param>
        <param index="4" label="Roll" units="rad">Trim roll angle.</param>
        <param index="5">Empty.</param>
        <param index="6">Empty.</param>
        <param index="7">Empty.</param>
      </entry>
    </enum>
    <enum name="MORPHWING_FEEDBACK">
      <description>State of the LQR feedback around the guidance's trim feed-forward (MW_FB_ENABLE).</description>
      <entry value="0" name="MORPHWING_FEEDBACK_OFF">
        <description>Feedback off: the paper's open loop (the trim is commanded as is).</description>
      </entry>
      <entry value="1" name="MORPHWING_FEEDBACK_ACTIVE">
        <description>Closed loop, every command inside its limits.</description>
      </entry>
      <entry value="2" name="MORPHWING_FEEDBACK_SATURATED">
        <description>Closed loop with at least one command at its limit (the integrator holds).</description>
      </entry>
      <entry value="3" name="MORPHWING_FEEDBACK_OPEN_LOOP">
        <description>The gains could not be computed at this trim: open loop until they can.</description>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="25000" name="MORPHWING_MORPH_STATE">
      <description>Morph, surface and guidance state of the morphing-wing vehicle. Wing angles are the left- and right-handed root Euler angles (sweep, dihedral, incidence; rotation order Z-X-Y), so equal left and right values mean a symmetric shape.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Simulation time.</field>
      <field type="float" name="sweep_left" units="rad">Left wing sweep, actual.</field>
      <field type="float" name="sweep_right" units="rad">Right wing sweep, actual.</field>
      <field type="float" name="dihedral_left" units="rad">Left wing dihedral, actual.</field>
      <field type="float" name="dihedral_right" units="rad">Right wing dihedral, actual.</field>
      <field type="float" name="incidence_left" units="rad">Left wing incidence, actual.</field>
      <field type="float" name="incidence_right" units="rad">Right wing incidence, actual.</field>
      <field type="float" name="sweep_left_cmd" units="rad">Left wing sweep, commanded.</field>
      <field type="float" name="sweep_right_cmd" units="rad">Right wing sweep, commanded.</field>
      <field type="float" name="dihedral_left_cmd" units="rad">Left wing dihedral, commanded.</field>
      <field type="float" name="dihedral_right_cmd" units="rad">Right wing dihedral, commanded.</field>
      <field type="float" name="incidence_left_cmd" units="rad">Left wing incidence, commanded.</field>
      <field type="float" name="incidence_right_cmd" units="rad">Right wing incidence, commanded.</field>
      <field type="float" name="elevator" units="rad">Elevator, actual (trailing edge down positive).</field>
      <field type="float" name="rudder" units="rad">Rudder, actual.</field>
      <field type="float" name="thrust" units="N">Thrust, actual.</field>
      <field type="float" name="elevator_cmd" units="rad">Elevator, commanded.</field>
      <field type="float" name="rudder_cmd" units="rad">Rudder, commanded.</field>
      <field type="float" name="thrust_cmd" units="N">Thrust, commanded.</field>
      <field type="float" name="target_alpha" units="rad">Requested trim angle of attack.</field>
      <field type="float" name="target_beta" units="rad">Requested trim sideslip.</field>
      <field type="float" name="target_roll" units="rad">Requested trim roll angle.</field>
      <field type="float" name="target_airspeed" units="m/s">Requested trim airspeed U.</field>
      <field type="float" name="trim_alpha" units="rad">Angle of attack of the commanded trim state (differs from the target when clamped or slewing).</field>
      <field type="float" name="trim_beta" units="rad">Sideslip of the commanded trim state.</field>
      <field type="float" name="alpha" units="rad">Achieved angle of attack.</field>
      <field type="float" name="beta" units="rad">Achieved sideslip.</field>
      <field type="float" name="airspeed" units="m/s">Achieved airspeed.</field>
      <field type="float" name="gamma" units="rad">Dihedral constraint angle.</field>
      <field type="uint32_t" name="guidance_failures">Failed trim solves since start.</field>
      <field type="uint8_t" name="clamped">1 when the target is outside the trim space and the guidance holds at its edge.</field>
      <field type="uint8_t" name="limiting_control" enum="MORPHWING_LIMIT">The limiting control when clamped.</field>
      <field type="uint8_t" name="constraint_side" enum="MORPHWING_CONSTRAINT_SIDE">Which wing carries the dihedral constraint.</field>
      <field type="uint8_t" name="morph_dof" enum="MORPHWING_MORPH_DOF">The active wing's morph degree of freedom.</field>
      <field type="uint8_t" name="active_wing">The actively morphing wing: 0 left, 1 right.</field>
      <field type="uint8_t" name="guidance_health" enum="MORPHWING_GUIDANCE_HEALTH">Guidance health.</field>
      <extensions/>
      <field type="float" name="fb_thrust" units="N">Feedback share of the thrust command (closed-loop command minus the trim's).</field>
      <field type="float" name="fb_elevator" units="rad">Feedback share of the elevator command.</field>
      <field type="float" name="fb_rudder" units="rad">Feedback share of the rudder command.</field>
      <field type="float" name="fb_incidence_sym" units="rad">Feedback share of the symmetric incidence command.</field>
      <field type="float" name="fb_incidence_asym" units="rad">Feedback share of the asymmetric incidence command (left = sym + asym, right = sym - asym).</field>
      <field type="float" name="fb_morph" units="rad">Feedback share of the active wing's morph DOF command.</field>
      <field type="uint8_t" name="feedback" enum="MORPHWING_FEEDBACK">State of the closed loop around the trim.</field>
      <field type="uint16_t" name="failed_channels">Failed actuator channels (MAV_CMD_INJECT_FAILURE): bit i set for channel i + 1 of the ACTUATOR_OUTPUT_STATUS mirror (1 thrust, 2 elevator, 3 rudder, 4-6 left sweep/dihedral/incidence, 7-9 right).</field>
    </message>
  </messages>
</mavlink>
