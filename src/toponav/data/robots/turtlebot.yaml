# Building-scale profile, about a TurtleBot3 Burger: 0.105 m body radius, 0.033 m wheels,
# 0.16 m axle, 0.22 m/s top speed (6.67 rad/s wheels), with a longer-range ring (3.5 m,
# like its LDS laser) so that real maps of buildings can be explored.
name: turtlebot
body_radius_m: 0.105
wheel_radius_m: 0.033
axle_length_m: 0.16
max_wheel_speed_radps: 6.67
sonar:
  count: 24
  range_m: 3.5
  aperture_rad: 0.2617993877991494
  rays_per_cone: 5
  noise_std_m: 0.01
  max_incidence_rad: null
  first_angle_rad: 0.0
