/* mps2-an386 (Cortex-M4F): code in SSRAM1 from 0, data in SSRAM2/3 from 0x20000000. The
   budgets the firmware is held to (64 KiB flash, 16 KiB RAM) are checked on the sizes, not
   here. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 512K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
