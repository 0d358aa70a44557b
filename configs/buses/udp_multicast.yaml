# python-can's udp_multicast interface: works between processes on any host, no kernel
# support needed. Unreliable by design (UDP), and filtering happens in user space.
interface: udp_multicast
channel: 239.74.163.2
bitrate: 500000        # not used by the interface; the bus-load figures assume it
options:
  port: 43113
