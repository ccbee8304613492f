"""The ROS 2 bridge: drive a live team with the online Controller (``terracover[ros]``).

:mod:`terracover.ros.loop` is the bridge's safety logic and needs no ROS: which robots are held,
what the controller is fed in their place, and the status of each tick.
:mod:`terracover.ros.bridge` and :mod:`terracover.ros.sim` are the two nodes (``terracover ros2``
and ``terracover ros2-sim``); they, and only they, import ``rclpy`` and the message packages.
"""
