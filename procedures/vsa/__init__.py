"""VSA-HD procedures' shared parts: position loop, actuator operations, analysis, figures."""
