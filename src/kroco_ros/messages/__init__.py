"""Between ROS messages and the core's arrays, shared by the nodes and the bag tools.

`topics` is the contract's topic table, `qos` the graph's QoS profiles, `convert` the
message conversions (CDR bytes <-> samples and windows), `sensors` the segmenter's sensor
inputs. Imports only the core, so the offline path (`kroco label`) never imports the
nodes package; only `qos` needs rclpy to import.
"""
