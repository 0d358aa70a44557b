"""The yaw platform as physics: dynamics, servo, sensors, disturbance, and the reference a test drives it with."""
