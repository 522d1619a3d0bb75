; Humanoid Hanoi with 3 boxes: b1 (smallest) .. b3 (largest) stacked at l1,
; the robot at its start away from the towers; move them all to l3.
(define (problem hanoi-3)
  (:domain box-rearrangement)
  (:objects
    b1 b2 b3 - box
    l1 l2 l3 origin - location)
  (:init
    (robot-at origin)
    (hand-empty)
    (on-floor b3 l1)
    (on b2 b3)
    (on b1 b2)
    (box-at b3 l1)
    (box-at b2 l1)
    (box-at b1 l1)
    (clear b1)
    (empty l2)
    (empty l3)
    (smaller b1 b2)
    (smaller b1 b3)
    (smaller b2 b3))
  (:goal (and (on-floor b3 l3) (on b2 b3) (on b1 b2))))
