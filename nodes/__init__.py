"""The nodes: the controller node (its sim link, vehicle links carrying LOCAL_POSITION_NED,
the ground-station port, signing, the fault layer) and the sim node (JSBSim behind
X-Plane's UDP). Sockets and processes live here and below; the control itself is the
pure core's (controllers/)."""
