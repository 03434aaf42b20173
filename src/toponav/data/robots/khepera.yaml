# The Webots Khepera model with the paper's 24-sonar ring (Szabo, section 2).
# Top speed: 0.0075 m * 10 rad/s = 0.075 m/s.
name: khepera
body_radius_m: 0.0285
wheel_radius_m: 0.0075
axle_length_m: 0.052
max_wheel_speed_radps: 10.0
sonar:
  count: 24
  range_m: 0.15
  aperture_rad: 0.2617993877991494     # 15 degrees full cone
  rays_per_cone: 5
  noise_std_m: 0.002
  max_incidence_rad: 0.39269908169872414  # 22.5 degrees: Webots' sonar rule
  first_angle_rad: 0.0
