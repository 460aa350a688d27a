<!-- The whole system on one roslaunch: the PyBullet simulation, vision, movement and (unless
     client:=false) the client that sorts the table until it is empty.

       roslaunch ur5_block_sorter sorter.launch seed:=3 blocks:=8
       roslaunch ur5_block_sorter sorter.launch client:=false   (services up for rosservice call)
       roslaunch ur5_block_sorter sorter.launch rviz:=true      (and RViz: robot, cloud, markers, path)
       roslaunch ur5_block_sorter sorter.launch design:=castle  (build a structure instead of sorting)

     scripts/start_system does the same without roslaunch, and adds the episode's report.
     Their private parameters are documented at the top of each script in scripts/.

     Names: the nodes' names and every topic and service name they use are relative
     (ur5_block_sorter.ros.names); in the root namespace they are docs/interface.md's. Push the
     whole launch into a namespace as any ROS launch:

       roslaunch ur5_block_sorter sorter.launch __ns:=arm2    (or ROS_NAMESPACE=arm2 roslaunch ...)
       <group ns="arm2"><include file="$(find ur5_block_sorter)/launch/sorter.launch"/></group>

     and the services are /arm2/vision, /arm2/movement_handler, /arm2/sim/reset, the topics
     /arm2/ur5/joint_states ...; remap one name with <remap from="ur5/joint_states"
     to="/other/joint_states"/> around the include (or inside a node). /clock, /tf, /tf_static
     and the /use_sim_time parameter stay global (ROS conventions): one simulation per master. -->
<launch>
  <arg name="blocks" default="8" doc="blocks in the scene"/>
  <arg name="seed" default="0" doc="scene seed"/>
  <arg name="poses" default="upright" doc="upright: every block on its bottom; any: each on its bottom, a lateral side or its top"/>
  <arg name="noise" default="0.002" doc="depth noise sigma of the simulated camera (m; the course's: 0.007)"/>
  <arg name="block_meshes" default="" doc="a folder of the 11 classes' STL files (locosim's layout or flat); empty: the project's models"/>
  <arg name="use_sim_time" default="true" doc="every node on the simulation's /clock"/>
  <arg name="realtime" default="false" doc="run the simulation at real time"/>
  <arg name="design" default="" doc="build this structure (a design file or a shipped design's name: castle, wall, staircase) instead of sorting: the scene holds its materials and distractors"/>
  <arg name="distractors" default="2" doc="with design: blocks of random classes beside the materials"/>
  <arg name="client" default="true" doc="start the client (it ends the launch when the table is empty)"/>
  <arg name="rviz" default="false" doc="start RViz with rviz/sorter.rviz (scripts/setup --rviz installs it)"/>

  <!-- global: rospy reads /use_sim_time whatever the namespace -->
  <param name="/use_sim_time" value="$(arg use_sim_time)"/>

  <node pkg="ur5_block_sorter" type="sim_node" name="sim_node" output="screen">
    <param name="blocks" value="$(arg blocks)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="poses" value="$(arg poses)"/>
    <param name="noise" value="$(arg noise)"/>
    <param name="block_meshes" value="$(arg block_meshes)"/>
    <param name="realtime" value="$(arg realtime)"/>
    <param name="design" value="$(arg design)"/>
    <param name="distractors" value="$(arg distractors)"/>
  </node>
  <node pkg="ur5_block_sorter" type="movement_node" name="movement_node" output="screen"/>
  <node pkg="ur5_block_sorter" type="vision_node" name="vision_node" output="screen"/>
  <node if="$(arg client)" pkg="ur5_block_sorter" type="client_node" name="client" output="screen"
        required="true">
    <param name="design" value="$(arg design)"/>
  </node>
  <!-- RViz's topics in rviz/sorter.rviz are the root namespace's: under __ns set them in RViz -->
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find ur5_block_sorter)/rviz/sorter.rviz"/>
</launch>
