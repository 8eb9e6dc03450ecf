"""The LPC1768 image on an emulated mbed: the Unicorn engine's Cortex-M3 (cortex_m3.py, ppb.py) and register
models of the peripherals the image uses (lpc1768/), its UART0 on a pty (run.py), for `hilstation emu`.

A device edge like hilstation.sim, but what runs is the firmware image itself, not a Python model of it."""
