# both robot-link sections, flow and block style, hex and decimal ids
tick: {period_s: 0.008}
shaping: {mode: path}
link:
  dobot:
    host: 10.0.0.1
    dialect: v4
    servo_every_n_ticks: 0
  can:
    interface: vcan3
    sync_every_n_ticks: 2
    sync_cob_id: 0x081
    sync_counter: true
    rpdo_number: 2
    tpdo_number: 3
    rpdo_cob_base: 0x300
    tpdo_cob_base: 896
    configure_pdos: false
    rpdo: [0x6040, 0x607A, 0x6060]
    tpdo: [0x6041, 0x6064, 0x6061]
    heartbeat_period_ms: 50
    heartbeat_timeout_s: 0.2
    joints:
      - {node_id: 11, counts_per_rad: -1.0e6, offset_counts: 5, rated_torque_nm: 80}
      - {node_id: 12}
      - {node_id: 13}
      - {node_id: 14}
      - {node_id: 15}
      - {node_id: 16, rated_torque_nm: 12.5}
