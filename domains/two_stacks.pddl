; Split one tower of four boxes (b4 largest at the bottom .. b1 on top, at l1)
; into two towers of two: b4 with b2 on it at l2, b3 with b1 on it at l3.
; Every move obeys the Hanoi size order.
(define (problem two-stacks)
  (:domain box-rearrangement)
  (:objects
    b1 b2 b3 b4 - box
    l1 l2 l3 origin - location)
  (:init
    (robot-at origin)
    (hand-empty)
    (on-floor b4 l1) (on b3 b4) (on b2 b3) (on b1 b2)
    (box-at b4 l1) (box-at b3 l1) (box-at b2 l1) (box-at b1 l1)
    (clear b1)
    (empty l2) (empty l3)
    (smaller b1 b2) (smaller b1 b3) (smaller b1 b4)
    (smaller b2 b3) (smaller b2 b4)
    (smaller b3 b4))
  (:goal (and (on-floor b4 l2) (on b2 b4) (on-floor b3 l3) (on b1 b3))))
