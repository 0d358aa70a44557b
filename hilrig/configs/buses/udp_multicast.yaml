# python-can's udp_multicast interface, as it is: it joins the group on the default network
# interface and sends with TTL 1, so the rig's frames reach the LOCAL NETWORK and any host
# there can inject frames. Use it only to span machines on purpose (hilrig warns when it
# opens it); udp_loopback.yaml is the same protocol confined to this host.
interface: udp_multicast
channel: 239.74.163.2
bitrate: 500000        # not used by the interface; the bus-load figures assume it
options:
  port: 43113
  hop_limit: 1
