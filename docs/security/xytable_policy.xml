<?xml version="1.0" encoding="UTF-8"?>
<!-- SROS2 access-control policy for the xytable rig (docs/security.md). Only the controller's
     enclave may publish table/setpoint; the hardware's only subscribes to it. Generate the
     artifacts on a full ROS 2 Jazzy install (not possible with the PyPI wheels: their Fast DDS
     is built without DDS Security). The <xi:include> lines pull in the parameter services,
     /rosout and /parameter_events every node has, from sros2's own policy/common/node.xml:
     point href at your install's copy (ros2 pkg prefix sros2). -->
<policy version="0.2.0" xmlns:xi="http://www.w3.org/2001/XInclude">
  <enclaves>
    <enclave path="/xytable/controller">
      <profiles>
        <profile ns="/" node="xytable_controller">
          <xi:include href="common/node.xml" xpointer="xpointer(/profile/*)"/>
          <topics publish="ALLOW">
            <topic>table/setpoint</topic>
            <topic>table/run_end</topic>
            <topic>controller/state</topic>
            <topic>trajectory/request</topic>
            <topic>diagnostics</topic>
            <topic>parameter_changes</topic>
            <topic>joint_states</topic>
            <topic>table/position</topic>
            <topic>trajectory/reference_point</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>table/encoder</topic>
            <topic>trajectory/reference</topic>
            <topic>clock</topic>
            <topic>table/paused</topic>
            <topic>xytable_hw_sim/transition_event</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/xytable/hardware">
      <profiles>
        <profile ns="/" node="xytable_hw_sim">
          <xi:include href="common/node.xml" xpointer="xpointer(/profile/*)"/>
          <topics publish="ALLOW">
            <topic>table/encoder</topic>
            <topic>table/truth</topic>
            <topic>clock</topic>
            <topic>diagnostics</topic>
            <topic>table/paused</topic>
            <topic>~/transition_event</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>table/setpoint</topic>
            <topic>table/run_end</topic>
            <topic>recorder/progress</topic>
          </topics>
          <!-- the lifecycle (deactivate is always the safe direction; activate after a fault
               arms only through the commander handshake) and the lockstep pause/step -->
          <services reply="ALLOW">
            <service>~/change_state</service>
            <service>~/get_state</service>
            <service>~/get_available_states</service>
            <service>~/get_available_transitions</service>
            <service>~/get_transition_graph</service>
            <service>~/pause</service>
            <service>~/resume</service>
            <service>~/step</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/xytable/trajectory">
      <profiles>
        <profile ns="/" node="xytable_trajectory">
          <xi:include href="common/node.xml" xpointer="xpointer(/profile/*)"/>
          <topics publish="ALLOW">
            <topic>trajectory/reference</topic>
            <topic>trajectory/path</topic>
            <topic>diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>trajectory/request</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/xytable/recorder">
      <profiles>
        <profile ns="/" node="xytable_recorder">
          <xi:include href="common/node.xml" xpointer="xpointer(/profile/*)"/>
          <topics publish="ALLOW">
            <topic>recorder/progress</topic>
          </topics>
        </profile>
        <profile ns="/" node="xytable_recorder_tap">
          <topics subscribe="ALLOW">
            <topic>table/encoder</topic>
            <topic>table/setpoint</topic>
            <topic>table/truth</topic>
            <topic>table/run_end</topic>
            <topic>trajectory/reference</topic>
            <topic>controller/state</topic>
            <topic>clock</topic>
            <topic>diagnostics</topic>
            <topic>parameter_changes</topic>
            <topic>joint_states</topic>
            <topic>table/position</topic>
            <topic>trajectory/reference_point</topic>
            <topic>trajectory/path</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
