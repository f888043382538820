"""Controllers: from a plant's ``Measurement`` to its ``Command``.

``WalkingController`` drives the robot (MPC -> swing feet -> whole-body IK -> joint targets);
``IdealPlantController`` drives the ideal LIPM plant (the first jerk of each plan). Neither owns a
plant object or reads a plant's internals.
"""
