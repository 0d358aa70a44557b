# Linux SocketCAN virtual CAN. Bring it up with `hilrig vcan` (or tools/vm-run on a
# kernel without SocketCAN). vcan has no bitrate: the bus-load figures assume 500 kbit/s.
interface: socketcan
channel: vcan0
bitrate: 500000
