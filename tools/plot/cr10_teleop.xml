<?xml version='1.0' encoding='UTF-8'?>
<!-- PlotJuggler layout for the live telemetry of cr10-teleop (README, "Bench testing"): start
     Streaming > UDP Server with protocol JSON and the embedded "timestamp", then load this file.
     Series names are the telemetry's JSON keys with PlotJuggler's "/" prefix. -->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="path and speed" containers="1">
   <Container>
    <DockSplitter orientation="|" count="2" sizes="0.4;0.6">
     <DockArea name="TCP path x-y [m]: executed (red), intended by the operator (grey, mode path)">
      <plot mode="XYPlot" style="Lines" flip_x="false" flip_y="false">
       <limitY/>
       <curve name="executed" curve_x="/tcp_x_m" curve_y="/tcp_y_m" color="#d62728"/>
       <curve name="intended" curve_x="/intended_x_m" curve_y="/intended_y_m" color="#7f7f7f"/>
      </plot>
     </DockArea>
     <DockSplitter orientation="-" count="4" sizes="0.25;0.25;0.25;0.25">
      <DockArea name="TCP speed [m/s]">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY/>
        <curve name="/tcp_speed_mps" color="#d62728"/>
        <curve name="/cmd_speed_mps" color="#000000"/>
       </plot>
      </DockArea>
      <DockArea name="curvature (shaper [1/unit], path [1/m])">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY/>
        <curve name="/curvature" color="#2ca02c"/>
        <curve name="/path_curvature_per_m" color="#17becf"/>
       </plot>
      </DockArea>
      <DockArea name="gain [-] and lag [m] (mode path)">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY/>
        <curve name="/gain" color="#1f77b4"/>
        <curve name="/lag_m" color="#ff7f0e"/>
       </plot>
      </DockArea>
      <DockArea name="state (0 IDLE, 1 ACTIVE, 2 STOPPING, 3 FAULT), mode, faults">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY/>
        <curve name="/state" color="#9467bd"/>
        <curve name="/mode" color="#7f7f7f"/>
        <curve name="/faults" color="#d62728"/>
       </plot>
      </DockArea>
     </DockSplitter>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="joints" containers="1">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.333333;0.333333;0.333333">
      <DockArea name="commanded joint speeds [rad/s]">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY/>
        <curve name="/qd_cmd1_radps" color="#1f77b4"/>
        <curve name="/qd_cmd2_radps" color="#ff7f0e"/>
        <curve name="/qd_cmd3_radps" color="#2ca02c"/>
        <curve name="/qd_cmd4_radps" color="#d62728"/>
        <curve name="/qd_cmd5_radps" color="#9467bd"/>
        <curve name="/qd_cmd6_radps" color="#8c564b"/>
       </plot>
      </DockArea>
      <DockArea name="measured joint torques [N m]">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY/>
        <curve name="/tau1_nm" color="#1f77b4"/>
        <curve name="/tau2_nm" color="#ff7f0e"/>
        <curve name="/tau3_nm" color="#2ca02c"/>
        <curve name="/tau4_nm" color="#d62728"/>
        <curve name="/tau5_nm" color="#9467bd"/>
        <curve name="/tau6_nm" color="#8c564b"/>
       </plot>
      </DockArea>
      <DockArea name="measured joints [rad]">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY/>
        <curve name="/q1_rad" color="#1f77b4"/>
        <curve name="/q2_rad" color="#ff7f0e"/>
        <curve name="/q3_rad" color="#2ca02c"/>
        <curve name="/q4_rad" color="#d62728"/>
        <curve name="/q5_rad" color="#9467bd"/>
        <curve name="/q6_rad" color="#8c564b"/>
       </plot>
      </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="0"/>
 <Plugins/>
 <previouslyLoaded_Datafiles/>
 <previouslyLoaded_Streamer name="UDP Server"/>
 <customMathEquations/>
 <snippets/>
</root>
