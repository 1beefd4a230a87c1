/* STM32F407VGT6: 1 MiB flash, 128 KiB SRAM (SRAM1 112 KiB + SRAM2 16 KiB,
   contiguous). The 64 KiB CCM RAM at 0x1000_0000 is not used (no DMA access;
   nothing here needs it). */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
