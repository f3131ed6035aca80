# Servos of urdf/servo_humanoid.urdf: an OP3-like upper body on one DYNAMIXEL bus.
# Format: docs/dynamixel.md. Arms: XM430-W350, head: XL430-W250, IDs 1..8, 1 Mbit/s.
# Calibration: zero_offset_ticks is the servo position with the joint at zero (arms
# hanging, head looking forward); measure it on your robot (torque off, read Present
# Position) and adjust. direction -1 where the servo is mounted mirrored.
version: 1
bus:
  port: /dev/ttyUSB0            # or /dev/serial/by-id/usb-FTDI_..., which survives replugging
  baud_rate: 1000000
  protocol: 2.0
  latency_timer_ms: 1           # also set the adapter's: see docs/dynamixel.md
  fast_sync_read: auto          # on when every servo's firmware has it (X430 >= v45)
  return_delay_us: 0            # written at connect: the factory 500 us per reply makes
                                # 9 or more servos answer after the SDK stopped waiting
safety:
  command_timeout_s: 0.5        # no command for 0.5 s: hold the measured posture
  on_hardware_error: hold       # report | hold | torque_off
  watchdog_ms: 100              # servos stop 100 ms after this process stops talking
                                # (also after SIGKILL); 20..2540 in steps of 20, 0 = off
  diagnostics_period_s: 0.5
  retry_period_s: 0.5
  resume_after_reconnect: true
  max_step_dt_s: 0.05           # goal steps <= max_velocity x this (dynamixel_node: 1/rate)
joints:
  r_sho_pitch:
    {id: 1, model: XM430-W350, zero_offset_ticks: 2048, direction: 1,
     min_rad: -3.0, max_rad: 1.0, max_velocity_rad_s: 3.0}
  l_sho_pitch:
    {id: 2, model: XM430-W350, zero_offset_ticks: 2048, direction: -1,
     min_rad: -3.0, max_rad: 1.0, max_velocity_rad_s: 3.0}
  r_sho_roll:
    {id: 3, model: XM430-W350, zero_offset_ticks: 2048, direction: 1,
     min_rad: -1.6, max_rad: 0.3, max_velocity_rad_s: 3.0}
  l_sho_roll:
    {id: 4, model: XM430-W350, zero_offset_ticks: 2048, direction: 1,
     min_rad: -0.3, max_rad: 1.6, max_velocity_rad_s: 3.0}
  r_el:
    {id: 5, model: XM430-W350, zero_offset_ticks: 2048, direction: 1,
     min_rad: -0.1, max_rad: 2.5, max_velocity_rad_s: 3.0}
  l_el:
    {id: 6, model: XM430-W350, zero_offset_ticks: 2048, direction: -1,
     min_rad: -0.1, max_rad: 2.5, max_velocity_rad_s: 3.0}
  head_pan:
    {id: 7, model: XL430-W250, zero_offset_ticks: 2048, direction: 1,
     min_rad: -1.5, max_rad: 1.5, max_velocity_rad_s: 4.0}
  head_tilt:
    {id: 8, model: XL430-W250, zero_offset_ticks: 2048, direction: 1,
     min_rad: -0.6, max_rad: 0.8, max_velocity_rad_s: 4.0,
     position_gains: {p: 640, i: 0, d: 4000}}
