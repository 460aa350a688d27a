"""Starting and stopping the processes of the system (roscore, nodes); no rospy here."""
