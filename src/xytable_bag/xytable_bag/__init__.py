"""Recording of every topic of the rig to rosbag2 MCAP bags, bag repair after a crash, and replay."""
