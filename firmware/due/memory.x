/* ATSAM3X8E (Arduino Due): 512 KiB flash in two banks from 0x0008_0000; SRAM0 (64 KiB) mirrored
   at 0x2007_0000 so that it runs on into SRAM1 (32 KiB at 0x2008_0000): 96 KiB contiguous. */
MEMORY
{
  FLASH : ORIGIN = 0x00080000, LENGTH = 512K
  RAM   : ORIGIN = 0x20070000, LENGTH = 96K
}
