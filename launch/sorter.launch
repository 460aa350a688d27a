<!-- The whole system on one roslaunch: the PyBullet simulation, vision, movement and (unless
     client:=false) the client that sorts the table until it is empty.

       roslaunch ur5_block_sorter sorter.launch seed:=3 blocks:=8
       roslaunch ur5_block_sorter sorter.launch client:=false   (services up for rosservice call)

     scripts/start_system does the same without roslaunch, and adds the episode's report. The
     nodes' names are relative: push the launch into a namespace, or remap, as any ROS launch.
     Their private parameters are documented at the top of each script in scripts/. -->
<launch>
  <arg name="blocks" default="8" doc="blocks in the scene"/>
  <arg name="seed" default="0" doc="scene seed"/>
  <arg name="noise" default="0.002" doc="depth noise sigma of the simulated camera (m; the course's: 0.007)"/>
  <arg name="block_meshes" default="" doc="a folder of the 11 classes' STL files (locosim's layout or flat); empty: the project's models"/>
  <arg name="use_sim_time" default="true" doc="every node on the simulation's /clock"/>
  <arg name="realtime" default="false" doc="run the simulation at real time"/>
  <arg name="client" default="true" doc="start the client (it ends the launch when the table is empty)"/>

  <param name="use_sim_time" value="$(arg use_sim_time)"/>

  <node pkg="ur5_block_sorter" type="sim_node" name="sim_node" output="screen">
    <param name="blocks" value="$(arg blocks)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="noise" value="$(arg noise)"/>
    <param name="block_meshes" value="$(arg block_meshes)"/>
    <param name="realtime" value="$(arg realtime)"/>
  </node>
  <node pkg="ur5_block_sorter" type="movement_node" name="movement_node" output="screen"/>
  <node pkg="ur5_block_sorter" type="vision_node" name="vision_node" output="screen"/>
  <node if="$(arg client)" pkg="ur5_block_sorter" type="client_node" name="client" output="screen"
        required="true"/>
</launch>
