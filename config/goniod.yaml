# goniod configuration — runs out of the box with no hardware: a synthetic
# camera renders a rudder turning along a sine, measurements go to a candump
# log in the working directory and to a Modbus TCP server on 127.0.0.1:1502.
#
#   build/bin/goniod --config config/goniod.yaml
#   build/bin/goniod --check-config config/goniod.yaml
#
# Paths of inputs (calibrations, scenes, image folders, state_dir) are relative
# to this file's folder; paths of outputs (logs) to the working directory.
# Every key is optional unless marked required; the values shown are defaults
# unless noted. Unknown keys are errors.

# Tare (zero offset) and direction per axis, written by goniod, kept across
# restarts: <axis>.state.yaml and goniod's copy <axis>.state.yaml.bak. A state
# file goniod cannot trust at start-up falls back to the copy; with no good
# copy the axis publishes no angle (StateRefused) until a command or a reload
# sets a state. Packaged installs use /var/lib/goniod.
state_dir: state

# No fresh measurement of an axis for this long: every output says "stale".
# (The synthetic camera renders each new frame, 25-35 ms of CPU, so this demo
# config runs it at 15 fps with 300 ms; a real camera at 30+ fps: 100-150 ms.)
stale_timeout_ms: 300

# One CSV line per measurement (empty: none).
session_log: goniod-session.csv

axes:
  - name: rudder                                  # required: a-z 0-9 _ -, names the state file
    calibration: calibration/synthetic-rudder.yaml   # required: from `gonio calibrate axis`
    direction: 1                                  # default sign; the state file's value wins
    tracking: true                                # predict and refine corners frame to frame
    mismatch_alarm_frames: 5                      # consecutive frames the calibration no longer fits
                                                  # (camera moved) -> CalibrationMismatch alarm bit
    camera:
      backend: synthetic                          # folder | video | synthetic | aravis | v4l2
                                                  # | libcamera
      fps: 15
      buffer_frames: 2
      synthetic:
        scene: calibration/synthetic-rudder.yaml  # the scene the renderer draws (the truth)
        mode: grid                                # exact | grid | ring
        grid_step_deg: 0.01
        time_origin: start                        # start | epoch
        render: {blur_px: 0.8, noise_grey: 1.5}
        trajectory: {kind: sine, amplitude_deg: 20, frequency_hz: 0.1, offset_deg: 0}
      # folder/video backends: path: DIR or FILE, loop: true, as_fast_as_possible: false
      # aravis backend (GigE Vision / USB3 Vision; built when libaravis-dev is found):
      #   backend: aravis
      #   aravis:
      #     device: 192.168.1.20                  # IP address (opened directly), or id / serial
      #                                           # (found by a discovery broadcast; `gonio cameras`
      #                                           # lists them); empty: the first
      #     pixel_format: Mono8                   # Mono8 | Mono10 | Mono12 | Mono16 (reduced to 8 bit:
      #                                           # the vision core takes 8-bit frames)
      #                                           # | BayerRG8 | BayerGR8 | BayerGB8 | BayerBG8 (to grey)
      #     offset_x: 0                           # region; width/height 0: the camera's own
      #     offset_y: 0
      #     width: 0
      #     height: 0
      #     exposure_us: 0                        # > 0: set; else the camera's own
      #     gain: -1                              # >= 0: set
      #     frame_rate: 0                         # > 0: set (free running)
      #     trigger: free                         # free (at frame_rate) | software (goniod fires
      #                                           # TriggerSoftware for each frame it wants) | an
      #                                           # input line: Line0, Line1, ... (rising edge)
      #     packet_size: 0                        # GigE: 0 negotiates the largest packet the path
      #                                           # passes (jumbo frames need MTU 9000); > 0: bytes
      #     socket_buffer_bytes: 0                # GigE: receive buffer, 0 = four frames; capped
      #                                           # by net.core.rmem_max (Debian 212992: raise it,
      #                                           # sysctl net.core.rmem_max=8388608)
      #     packet_resend: true                   # GigE: ask the camera again for lost packets
      #     packet_socket: false                  # GigE: true = Aravis' AF_PACKET ring (needs
      #                                           # CAP_NET_RAW): less CPU at high rates, but
      #                                           # packets reach goniod up to 5 ms late
      #     stream_priority: normal               # the packet-receiving thread: normal | high
      #                                           # (nice -10) | realtime (SCHED_RR 10); needs
      #                                           # CAP_SYS_NICE or rtkit, else stays normal
      #     buffers: 8                            # stream buffer pool depth (1 to 64)
      #     lost_after_ms: 3000                   # no frame this long: camera fault, then reopen
      #     reopen_every_ms: 1000                 # reopen attempts at most this often
      # v4l2 backend (USB/UVC and CSI cameras through the kernel's V4L2; `gonio cameras` lists them):
      #   backend: v4l2
      #   v4l2:
      #     device: /dev/video0                   # the capture node
      #     pixel_format: ""                      # GREY | Y10 | Y12 | Y16 (reduced to 8 bit) | YUYV
      #                                           # (its Y) | MJPG (decoded to grey); "": the first
      #                                           # of these the camera offers
      #     width: 0                              # both 0: the camera's current size; else exactly
      #     height: 0                             # this size (one it cannot give is an error)
      #     frame_rate: 0                         # > 0: set (VIDIOC_S_PARM); else the camera's own
      #     exposure_us: 0                        # > 0: set, in the camera's 100 us steps, auto off
      #     gain: -1                              # >= 0: set (the camera's units), auto gain off
      #     buffers: 4                            # mmap buffers asked of the driver (2 to 64)
      #     lost_after_ms: 3000                   # no frame this long, or unplugged: camera fault
      #     reopen_every_ms: 1000                 # reopen attempts at most this often
      # libcamera backend (Raspberry Pi-class CSI sensors; built when libcamera-dev is found;
      # `gonio cameras` lists the ids; LIBCAMERA_LOG_LEVELS=*:WARN quietens libcamera's log):
      #   backend: libcamera
      #   libcamera:
      #     device: "/base/soc/i2c0mux/i2c@1/imx219@10"  # libcamera's camera id; empty: the first
      #     role: viewfinder                      # viewfinder | video | still (libcamera's defaults)
      #     pixel_format: ""                      # R8 | NV12 | NV21 | YUV420 | YVU420 | NV16 | NV61
      #                                           # | YUV422 | YUYV | YVYU | UYVY | VYUY | BGR888
      #                                           # | RGB888 | XRGB8888 | XBGR8888 | ARGB8888
      #                                           # | ABGR8888 (all to grey); empty: the first offered
      #     width: 0                              # 0/0: the role's size; the camera may adjust it
      #     height: 0
      #     exposure_us: 0                        # > 0: auto exposure off, this time (the camera
      #                                           # must have ExposureTime); else automatic
      #     gain: 0                               # > 0: analogue gain (1 = none)
      #     frame_rate: 0                         # > 0: a fixed frame duration of 1/frame_rate
      #     buffers: 0                            # 0: libcamera's count for the role; else 1 to 64
      #     lost_after_ms: 3000                   # no frame this long: camera fault, then reopen
      #     reopen_every_ms: 1000                 # reopen attempts at most this often
    estimator:
      max_sigma_deg: 0.05                         # refuse answers less sure than this
      max_rms_px: 1.5
      eligibility_ratio: 6                        # d_max / d_min (Dong sec. 5.B.1); 0 disables
      min_points: 6
      mismatch_floor_px: 0.1                      # corner noise floor (px RMS per point) of the
                                                  # moved-camera test; the calibration's rms_px if larger
      mismatch_p: 1.0e-6                          # its false-alarm probability per frame
    rate:                                         # a bank of Kalman filters, 24 down to 0.375 Hz (issue 12)
      rate_bandwidth_hz: 24                       # the rate follows motion up to about this frequency
                                                  # without lag; lower = less noise on holds, more lag
                                                  # on fast motion. No setting delays a steady
                                                  # acceleration. At 60 fps and 0.003 deg answers
                                                  # (bench/README.md, "Issue 12"): RMS rate error on
                                                  # a hold / on a 2 Hz, 1 deg sine; delay on a 1 Hz sine
                                                  #    6: 0.012 / 0.69 deg/s; none (1.3 ms ahead)
                                                  #   12: 0.017 / 0.36 deg/s; none (1.3 ms ahead)
                                                  #   24: 0.026 / 0.36 deg/s; none (1.3 ms ahead), the default
                                                  #   48: 0.047 / 0.36 deg/s; none (0.7 ms ahead)
                                                  # (the old accel_noise_deg_s2 is refused: use this)
      min_updates: 3                              # the rate is invalid until this many answers since a
      max_rate_sigma_deg_s: 5.0                   # (re)start and its 1-sigma is at most this
    detector:
      min_spacing_px: 6

outputs:
  can:
    enabled: true
    transport: log                                # log (candump file) | socketcan
    log_path: goniod-can.log                      # replay: canplayer -I goniod-can.log
    interface: can0                               # socketcan interface, and the name in the log
    base_id: 0x120                                # config/gonio.dbc describes every frame
    extended_ids: false
    axis_stride: 0x10
    publish_period_ms: 0                          # 0: on every measurement; else a fixed period
    commands_enabled: true                        # tare / enable frames (see config/gonio.dbc)
  modbus:
    enabled: true
    transport: tcp                                # tcp | rtu
    address: 127.0.0.1                            # 0.0.0.0 to serve the network
    port: 1502                                    # the Modbus standard port is 502 (needs root or CAP_NET_BIND_SERVICE)
    word_order: ABCD                              # ABCD | CDAB; config/modbus-map.md
    max_clients: 32                               # more connections are refused
    idle_timeout_ms: 60000                        # a silent client is closed after this
    request_timeout_ms: 1000                      # a half-sent request is dropped after this
    # rtu: rtu_device: /dev/ttyUSB0, rtu_baud: 19200, rtu_parity: E, unit_id: 1
