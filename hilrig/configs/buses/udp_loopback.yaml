# The default where there is no SocketCAN: python-can's udp_multicast protocol, confined to
# this host (hilrig's udp_loopback interface: bound to the group, joined on loopback only,
# TTL 0). Nothing leaves the host and nothing from the network gets in. `hilrig run`
# without --bus uses it on a free port of its own; this file names the well-known port,
# for nodes started by hand.
interface: udp_loopback
channel: 239.74.163.2
bitrate: 500000        # not used by the interface; the bus-load figures assume it
options:
  port: 43113
