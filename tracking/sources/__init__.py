"""Frame sources for the end-to-end pipeline: JRDB-format folders and ROS1/ROS2 bags."""
