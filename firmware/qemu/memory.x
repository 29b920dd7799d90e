/* Stellaris LM3S6965 (QEMU lm3s6965evb): 256 KiB flash at 0, 64 KiB SRAM. The last 16 bytes of
   SRAM are left out of RAM: scripts/firmware.sh puts a per-boot random seed there with QEMU's
   `-device loader` (QEMU's LM3S6965 has no TRNG); the stack starts below it. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 256K
  RAM   : ORIGIN = 0x20000000, LENGTH = 64K - 16
}
