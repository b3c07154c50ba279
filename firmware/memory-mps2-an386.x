/* Cortex-M4F (mps2-an386): declare a realistic tactile-MCU budget so overflow fails at link time. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 512K
  RAM   : ORIGIN = 0x20000000, LENGTH = 64K
}
