# /etc/goniod/goniod.yaml - goniod on a rig PC: one camera, SocketCAN, Modbus TCP.
#
# Before the first start:
#   1. set the camera below (`gonio cameras` lists what this PC sees);
#   2. calibrate the axis and put the result where `calibration:` points:
#        gonio capture ...  then  gonio calibrate axis ... -o /etc/goniod/calibration/rudder.yaml
#   3. bring the CAN interface up (ip link set can0 up type can bitrate 500000);
#   4. sudo goniod --check-config /etc/goniod/goniod.yaml   (says what is still missing)
#   5. sudo systemctl enable --now goniod
#
# Every key, its default and the other camera backends are explained in
# /usr/share/doc/gonio/examples/goniod.yaml (a demo that needs no hardware).
# dpkg keeps this file across upgrades once you have edited it (a conffile).
# Relative paths of inputs are relative to this file's folder (/etc/goniod).

# Tare and direction per axis, written by goniod (systemd's StateDirectory=).
state_dir: /var/lib/goniod

# No fresh measurement for this long: every output says "stale" (30+ fps camera).
stale_timeout_ms: 150

# One CSV line per measurement, in /var/log/goniod (the service's working
# directory); "" for none. It grows by about 100 bytes a frame: rotate it.
session_log: ""

axes:
  - name: rudder
    calibration: calibration/rudder.yaml          # from `gonio calibrate axis`
    camera:
      backend: v4l2                               # v4l2 (USB/UVC, CSI) | aravis (GigE/USB3 Vision)
      v4l2:
        device: /dev/video0
      # A GigE Vision camera instead:
      #   backend: aravis
      #   aravis: {device: 192.168.1.20}

outputs:
  can:
    enabled: true
    transport: socketcan
    interface: can0                               # frames: /usr/share/gonio/gonio.dbc
    base_id: 0x120
  modbus:
    enabled: true
    transport: tcp
    address: 0.0.0.0                              # every interface; 127.0.0.1 for this PC only
    port: 502                                     # the unit grants CAP_NET_BIND_SERVICE for it
                                                  # registers: /usr/share/gonio/modbus-map.md
