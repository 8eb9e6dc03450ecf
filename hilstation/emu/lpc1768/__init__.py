"""The mbed LPC1768: memory map, boot ROM, and the UM10360 register models of SYSCON, UART0, I2C1, TIMER0, WDT,
the pins and GPIO that the I2C wires go through, and the sensors on the bus."""
