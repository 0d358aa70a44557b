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
options: {}  # what your adapter needs, as below
  # CAN FD only: `fd: true` and the data-phase bitrate. hilrig's own DBC is classic CAN
  # (8-byte frames); FD matters when a rig's own DBC has longer frames.
  # fd: true
  # data_bitrate: 2000000
  #
  # receive_own_messages is hilrig's to set (false): a node that heard its own commands
  # back would count them in the probe's "servo free" check. An options key that is not the
  # interface's is an error (SocketCAN, udp) or a warning (vendor drivers), naming the known ones.
  #
  # Hardware filters: hilrig's nodes set python-can `can_filters` to the IDs they listen to
  # on SocketCAN and udp_loopback (the kernel drops the rest). On other interfaces they filter in user space,
  # because python-can's recv(0) then returns None for a filtered frame and the node could not
  # tell "nothing queued" from "something filtered"; a vendor adapter that filters in hardware
  # can be given its own filters here.
  # can_filters: [{can_id: 0x100, can_mask: 0x7FF}]
  #
  # Timestamps: SocketCAN stamps frames in the kernel; PCAN and Kvaser stamp them in the
  # adapter, on their own clock. hilrig times its loop on the host's monotonic clock and uses
  # frame timestamps only in logs, so either works; compare logs from two adapters by their
  # frames' order, not their timestamps.
