# A real rig's bus, through any python-can interface. Copy it, set what your adapter needs,
# then `hilrig doctor --bus real-rig.yaml` (the adapter, its driver and state, the frames
# it sees) and `hilrig probe --bus real-rig.yaml` (the rig's own frames), both listen-only,
# before anything is armed.
#
# interface / channel: python-can's names. SocketCAN `socketcan` + `can0`; PEAK `pcan` +
#   `PCAN_USBBUS1`; Kvaser `kvaser` + `0`; slcan `slcan` + `/dev/ttyACM0`; IXXAT `ixxat` + `0`.
#   A missing vendor driver gets its fix in hilrig's error message.
# bitrate: the nominal (arbitration) bitrate. It must match every node on the bus: a wrong
#   one shows up as error frames in the probe, or as silence. The bus-load figures use it.
interface: socketcan
channel: can0
bitrate: 500000
# options: what your adapter's python-can interface takes beside these, checked against it
#   (an unknown key is an error on SocketCAN and udp buses, a warning for vendor drivers).
#   CAN FD: on SocketCAN set both bitrates on the link (ip link set can0 type can bitrate
#   500000 dbitrate 2000000 fd on) and give `fd: true` here; PCAN and Kvaser take `fd: true`
#   and `data_bitrate: 2000000`. hilrig's own DBC is classic CAN (8-byte frames).
#   receive_own_messages and can_filters are hilrig's: each node listens to its own IDs.
#   Timestamps: SocketCAN stamps frames in the kernel; PCAN and Kvaser stamp them in the
#   adapter, on their own clock, and hilrig then times its loop from when it read them.
options: {}
