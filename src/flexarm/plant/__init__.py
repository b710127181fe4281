"""Block I: the plant — actuator, Coulomb friction, flexible link and environment."""
